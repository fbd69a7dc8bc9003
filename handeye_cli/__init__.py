"""handeye: hand-eye calibration toolchain for robot vision labs."""

__version__ = "0.1.0"
