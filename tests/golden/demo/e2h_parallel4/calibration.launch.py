"""Static transform base_link -> camera_optical_frame (base_T_cam) from handeye.

Same as: ros2 run tf2_ros static_transform_publisher --x 0.44987905961716956 --y -0.0002809293200359293 --z -0.19994399571494684 --qx -0.6750660368586836 --qy -0.6748246621724927 --qz 0.21078063378278813 --qw 0.21087684943069912 --frame-id base_link --child-frame-id camera_optical_frame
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
                arguments=["--x", "0.44987905961716956", "--y", "-0.0002809293200359293", "--z", "-0.19994399571494684", "--qx", "-0.6750660368586836", "--qy", "-0.6748246621724927", "--qz", "0.21078063378278813", "--qw", "0.21087684943069912", "--frame-id", "base_link", "--child-frame-id", "camera_optical_frame"],
            )
        ]
    )
