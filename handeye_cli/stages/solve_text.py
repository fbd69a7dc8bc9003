"""Text of `handeye solve`: the stderr summary, the noise words, the ROS 2 launch file (split from solve.py)."""

from __future__ import annotations

import numpy as np

from handeye_cli.convert import UNKNOWNS, pose_with_matrix  # noqa: F401
from handeye_cli.core.se3 import rotvec_from_matrix
from handeye_cli.model import Configuration, pose_from_dict, pose_to_dict


def ros_static_transform(calibration: dict, parent_frame: str, child_frame: str) -> str:
    """A ROS 2 launch file publishing the camera transform with tf2's static_transform_publisher."""
    cfg = Configuration(calibration["configuration"])
    x_key = UNKNOWNS[cfg][0]
    pose = pose_to_dict(pose_from_dict(calibration[x_key], x_key))
    (x, y, z), (qx, qy, qz, qw) = pose["translation_m"], pose["quat_xyzw"]
    args = [
        "--x", repr(x), "--y", repr(y), "--z", repr(z),
        "--qx", repr(qx), "--qy", repr(qy), "--qz", repr(qz), "--qw", repr(qw),
        "--frame-id", parent_frame, "--child-frame-id", child_frame,
    ]  # fmt: skip
    quoted = ", ".join(f'"{a}"' for a in args)
    return (
        f'"""Static transform {parent_frame} -> {child_frame} ({x_key}) from handeye.\n\n'
        f"Same as: ros2 run tf2_ros static_transform_publisher {' '.join(args)}\n"
        '"""\n\n'
        "from launch import LaunchDescription\n"
        "from launch_ros.actions import Node\n\n\n"
        "def generate_launch_description():\n"
        "    return LaunchDescription(\n"
        "        [\n"
        "            Node(\n"
        '                package="tf2_ros",\n'
        '                executable="static_transform_publisher",\n'
        f'                name="handeye_{x_key.lower()}",\n'
        f"                arguments=[{quoted}],\n"
        "            )\n"
        "        ]\n"
        "    )\n"
    )


def summary(calibration: dict) -> str:
    """A few lines for stderr: the result, what was assumed, how well it fits."""
    cfg = Configuration(calibration["configuration"])
    obs = calibration["observability"]
    lines = [f"{cfg.value}, {obs['robot']}, solver {calibration['solver']}"]
    if "axis_spread_deg" in obs and obs["dof"] == 4:
        lines[0] += f" (rotation axis spread {obs['axis_spread_deg']:.2f} deg)"
    for key in UNKNOWNS[cfg]:
        T = pose_from_dict(calibration[key], key)
        t_mm = ", ".join(f"{v:.2f}" for v in 1e3 * T[:3, 3])
        rv = ", ".join(f"{v:.3f}" for v in np.rad2deg(rotvec_from_matrix(T[:3, :3])))
        lines.append(f"{key}: t = [{t_mm}] mm, rotvec = [{rv}] deg")
    vc = calibration.get("vertical_correction")
    if vc and vc.get("applied"):
        given = vc.get("given_by", vc.get("source"))
        lines.append(
            f"  unobservable height fixed by {given} = {1e3 * vc['value_m']:.2f} mm "
            f"(1-sigma {1e3 * (vc.get('sigma_m') or 0.0):.2f} mm)"
        )
    noise = calibration["uncertainty"].get("noise")
    if noise:
        lines.append("  noise from the residuals: " + noise_words(noise))
    for t in calibration["uncertainty"].get("transforms", []):
        r = ", ".join(f"{v:.3f}" for v in t["rot_sigma_deg"])
        s = ", ".join(f"{v:.2f}" for v in t["trans_sigma_mm"])
        lines.append(f"  1-sigma {t['name']}: rot [{r}] deg, trans [{s}] mm")
    d = calibration["diagnostics"]
    rms = f"{d['loop_rot_rms_deg']:.3f} deg, {d['loop_trans_rms_mm']:.2f} mm"
    lines.append(f"loop residual RMS: {rms} over {d['n_poses']} poses")
    if "reproj_rms_px" in calibration:
        n_cams = d.get("refinement", {}).get("cameras", 1)
        lines.append(f"reprojection RMS: {calibration['reproj_rms_px']:.3f} px ({n_cams} camera(s), refined)")
    ref = d.get("error_vs_reference")
    for key in UNKNOWNS[cfg] if ref else ():
        if key in ref:
            e = ref[key]
            lines.append(
                f"error vs {ref['source']}: {key} {e['rot_deg']:.3f} deg, {e['trans_mm']:.2f} mm (z {e['z_mm']:+.2f} mm)"
            )
    return "\n".join(lines)


#: The option that fixes each mistake `filter`'s convention diagnosis names.


def noise_words(noise: dict) -> str:
    """``robot 0.98 mm (given 0.20), 0.078 deg (given 0.020); corners cam0 0.30 px`` for stderr."""
    parts = []
    for key, v in noise.items():
        if not isinstance(v, dict):
            continue
        unit = "px" if "." in key else ("x" if key.endswith("scale") else key.rsplit("_", 1)[-1])
        name = key.replace("_sigma", "").replace(f"_{unit}", "").replace("corner.", "corners ")
        given = "" if v["from_data"] else ", kept: the data do not check it"
        parts.append(f"{name} {v['estimate']:.3g} {unit} (given {v['given']:.3g}{given})")
    return "; ".join(parts)


#: Farthest a camera or a board can be from the robot (base or flange) in a real set-up, m.
