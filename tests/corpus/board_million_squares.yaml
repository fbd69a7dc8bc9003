type: chessboard
squares_x: 1000000
squares_y: 1000000
square_mm: 25.0
