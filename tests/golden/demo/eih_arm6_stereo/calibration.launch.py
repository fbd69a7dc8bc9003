"""Static transform tool0 -> camera_optical_frame (flange_T_cam) from handeye.

Same as: ros2 run tf2_ros static_transform_publisher --x 0.04021446252015293 --y -0.06013612225463424 --z 0.09000422982280178 --qx 0.030738503228297034 --qy 0.0061768695860146315 --qz 0.712901787995101 --qw 0.7005626534256517 --frame-id tool0 --child-frame-id camera_optical_frame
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
                arguments=["--x", "0.04021446252015293", "--y", "-0.06013612225463424", "--z", "0.09000422982280178", "--qx", "0.030738503228297034", "--qy", "0.0061768695860146315", "--qz", "0.712901787995101", "--qw", "0.7005626534256517", "--frame-id", "tool0", "--child-frame-id", "camera_optical_frame"],
            )
        ]
    )
