"""Static transform base_link -> camera_optical_frame (base_T_cam) from handeye.

Same as: ros2 run tf2_ros static_transform_publisher --x 0.4498790599655224 --y -0.00028089463486965566 --z -0.1999438852043835 --qx -0.6750660146784561 --qy -0.6748246844405416 --qz 0.21078064071367236 --qw 0.2108768422473266 --frame-id base_link --child-frame-id camera_optical_frame
"""

from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    return LaunchDescription(
        [
            Node(
                package="tf2_ros",
                executable="static_transform_publisher",
                name="handeye_base_t_cam",
                arguments=["--x", "0.4498790599655224", "--y", "-0.00028089463486965566", "--z", "-0.1999438852043835", "--qx", "-0.6750660146784561", "--qy", "-0.6748246844405416", "--qz", "0.21078064071367236", "--qw", "0.2108768422473266", "--frame-id", "base_link", "--child-frame-id", "camera_optical_frame"],
            )
        ]
    )
