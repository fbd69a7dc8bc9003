"""Static transform base_link -> camera_optical_frame (base_T_cam) from handeye.

Same as: ros2 run tf2_ros static_transform_publisher --x 0.44987906090631985 --y -0.00028089959670324344 --z -0.19994397486593776 --qx -0.6750660168394367 --qy -0.6748246817350455 --qz 0.21078064069602084 --qw 0.2108768440049947 --frame-id base_link --child-frame-id camera_optical_frame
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
                arguments=["--x", "0.44987906090631985", "--y", "-0.00028089959670324344", "--z", "-0.19994397486593776", "--qx", "-0.6750660168394367", "--qy", "-0.6748246817350455", "--qz", "0.21078064069602084", "--qw", "0.2108768440049947", "--frame-id", "base_link", "--child-frame-id", "camera_optical_frame"],
            )
        ]
    )
