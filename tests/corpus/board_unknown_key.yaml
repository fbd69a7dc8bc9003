type: chessboard
squares_x: 8
squares_y: 7
square_mm: 25.0
square_size: 25.0
