"""Static transform tool0 -> camera_optical_frame (flange_T_cam) from handeye.

Same as: ros2 run tf2_ros static_transform_publisher --x 0.040214460491703075 --y -0.06013613478343141 --z 0.0900042292601134 --qx 0.030738502762689093 --qy 0.006176870120979742 --qz 0.7129017882377413 --qw 0.7005626531944502 --frame-id tool0 --child-frame-id camera_optical_frame
"""

from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    return LaunchDescription(
        [
            Node(
                package="tf2_ros",
                executable="static_transform_publisher",
                name="handeye_flange_t_cam",
                arguments=["--x", "0.040214460491703075", "--y", "-0.06013613478343141", "--z", "0.0900042292601134", "--qx", "0.030738502762689093", "--qy", "0.006176870120979742", "--qz", "0.7129017882377413", "--qw", "0.7005626531944502", "--frame-id", "tool0", "--child-frame-id", "camera_optical_frame"],
            )
        ]
    )
