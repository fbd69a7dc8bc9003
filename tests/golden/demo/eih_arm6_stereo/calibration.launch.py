"""Static transform tool0 -> camera_optical_frame (flange_T_cam) from handeye.

Same as: ros2 run tf2_ros static_transform_publisher --x 0.04021444978436769 --y -0.06013612026579638 --z 0.09000421731106141 --qx 0.030738547276617595 --qy 0.006176833697080316 --qz 0.7129017605085693 --qw 0.7005626797800354 --frame-id tool0 --child-frame-id camera_optical_frame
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
                arguments=["--x", "0.04021444978436769", "--y", "-0.06013612026579638", "--z", "0.09000421731106141", "--qx", "0.030738547276617595", "--qy", "0.006176833697080316", "--qz", "0.7129017605085693", "--qw", "0.7005626797800354", "--frame-id", "tool0", "--child-frame-id", "camera_optical_frame"],
            )
        ]
    )
