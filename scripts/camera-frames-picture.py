#!/usr/bin/python3
"""Picture of the vision frames on the digital phantom (docs/camera-frames.md).

Draws the phantom's true skin and, as x/y/z triads (red/green/blue), the frames the vision tools
use: the phantom (RAS), the robot's base, the stereo rig's left and right cameras (with the left
camera's field of view), and for one hand-eye view the flange (gripper) and the board on it.

Usage: scripts/camera-frames-picture.py SKIN.ply RIG.json VIEWS.json -o PICTURE.png [--view N]
  SKIN.ply    phantom-sim truth --mesh (phantom frame, m)
  RIG.json    phantom-sim stereo-pair --rig (left_camera_to_phantom, baseline, intrinsics)
  VIEWS.json  phantom-sim hand-eye-views --setup eye-to-hand of the same rig (truth: camera_to_base,
              board_to_gripper; views: gripper_to_base)
Needs numpy, Pillow and open3d (Debian: python3-numpy python3-pil python3-open3d).
"""
import argparse
import json
import sys

import numpy as np
from PIL import Image, ImageDraw, ImageFont

W, H = 1200, 800
AXIS_M = 0.06


def font(size):
    try:  # Debian's fonts-dejavu-core; Pillow's small bitmap font otherwise
        return ImageFont.truetype("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", size)
    except OSError:
        return ImageFont.load_default()


def mat(rows):
    return np.array(rows, dtype=float)


def look_at(eye, target, up=(0.0, 1.0, 0.0)):
    """World (phantom) -> view frame: x right, y down, z forward."""
    eye, target, up = map(np.asarray, (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = -R @ eye
    return T


class View:
    def __init__(self, world_to_view, focal_px):
        self.T = world_to_view
        self.f = focal_px

    def project(self, p):
        q = self.T[:3, :3] @ np.asarray(p, dtype=float).T + self.T[:3, 3:4]
        return np.stack([W / 2 + self.f * q[0] / q[2], H / 2 + self.f * q[1] / q[2], q[2]], axis=-1)


def draw_skin(draw, view, vertices, triangles, light):
    corners = vertices[triangles]                      # (n, 3, 3)
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True) + 1e-12
    shade = 0.35 + 0.65 * np.abs(normals @ light)
    px = view.project(corners.reshape(-1, 3)).reshape(-1, 3, 3)
    order = np.argsort(-px[:, :, 2].mean(axis=1))      # far to near (painter's algorithm)
    for i in order:
        g = int(90 + 150 * shade[i])
        draw.polygon([tuple(px[i, k, :2]) for k in range(3)], fill=(g, int(g * 0.86), int(g * 0.78)))


def draw_frame(draw, view, T, label, length=AXIS_M, label_dy=-22):
    o = T[:3, 3]
    po = view.project(o[None])[0]
    for k, colour in enumerate([(220, 30, 30), (20, 160, 20), (30, 60, 230)]):
        pe = view.project((o + length * T[:3, k])[None])[0]
        draw.line([tuple(po[:2]), tuple(pe[:2])], fill=colour, width=4)
    draw.text((po[0] + 8, po[1] + label_dy), label, fill=(0, 0, 0), font=font(18))


def draw_frustum(draw, view, left_to_phantom, rig, depth=0.3):
    K = mat(rig["left"]["camera_matrix"])
    w, h = rig["image_size"]
    o = left_to_phantom[:3, 3]
    corners = []
    for u, v in [(0, 0), (w, 0), (w, h), (0, h)]:
        ray = np.array([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], 1.0]) * depth
        corners.append(left_to_phantom[:3, :3] @ ray + o)
    po = view.project(o[None])[0]
    pc = view.project(np.array(corners))
    for c in pc:
        draw.line([tuple(po[:2]), tuple(c[:2])], fill=(120, 120, 160), width=1)
    draw.line([tuple(c[:2]) for c in pc] + [tuple(pc[0, :2])], fill=(120, 120, 160), width=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("skin")
    ap.add_argument("rig")
    ap.add_argument("views")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--view", type=int, default=0, help="which hand-eye view's flange and board to draw")
    a = ap.parse_args()
    import open3d as o3d  # only here: --help works without it

    mesh = o3d.io.read_triangle_mesh(a.skin)
    vertices, triangles = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
    if len(triangles) == 0:
        sys.exit(f"{a.skin}: no triangles")
    rig = json.load(open(a.rig))
    views = json.load(open(a.views))
    if views.get("setup") != "eye-to-hand":
        sys.exit(f"{a.views}: not eye-to-hand views (setup {views.get('setup')!r})")
    left_to_phantom = mat(rig["left_camera_to_phantom"])
    camera_to_base = mat(views["truth"]["camera_to_base"])
    # The base's pose in the phantom frame through the one camera both files see.
    base_to_phantom = left_to_phantom @ np.linalg.inv(camera_to_base)
    right_to_left = np.eye(4)
    right_to_left[:3, 3] = -np.asarray(rig["R"]).T @ np.asarray(rig["T_m"])
    gripper_to_base = mat(views["views"][a.view]["gripper_to_base"])
    gripper_to_phantom = base_to_phantom @ gripper_to_base
    board_to_phantom = gripper_to_phantom @ mat(views["truth"]["board_to_gripper"])

    view = View(look_at(eye=(1.0, 0.9, -1.1), target=(0.0, 0.32, -0.2)), focal_px=1150.0)
    img = Image.new("RGB", (W, H), (250, 250, 250))
    draw = ImageDraw.Draw(img)
    draw_skin(draw, view, vertices, triangles, light=np.array([0.3, 0.9, -0.3]) / np.linalg.norm([0.3, 0.9, -0.3]))
    draw_frustum(draw, view, left_to_phantom, rig)
    pb, pg = view.project(base_to_phantom[None, :3, 3])[0], view.project(gripper_to_phantom[None, :3, 3])[0]
    draw.line([tuple(pb[:2]), tuple(pg[:2])], fill=(150, 150, 150), width=2)  # the arm, base to flange
    pk = view.project(board_to_phantom[None, :3, 3])[0]
    draw.line([tuple(pg[:2]), tuple(pk[:2])], fill=(150, 150, 150), width=2)  # the board's mount on the flange
    draw_frame(draw, view, np.eye(4), "phantom (RAS)", 0.1)
    draw_frame(draw, view, base_to_phantom, "base")
    draw_frame(draw, view, left_to_phantom, "left camera")
    draw_frame(draw, view, left_to_phantom @ right_to_left, "right camera", 0.04, label_dy=4)
    draw_frame(draw, view, gripper_to_phantom, f"gripper (view {a.view})")
    draw_frame(draw, view, board_to_phantom, "board", 0.04)
    legend = [
        "x red, y green, z blue; all transforms A_to_B (p_B = A_to_B p_A), metres",
        "left_camera_to_phantom = base_to_phantom * camera_to_base   (hand-eye eye-to-hand)",
        "right camera: x_right = R x_left + T (stereo-calibrate)",
        "board_to_camera_i = base_to_camera * gripper_to_base_i * board_to_gripper",
    ]
    for i, line in enumerate(legend):
        draw.text((16, 14 + 22 * i), line, fill=(0, 0, 0), font=font(16))
    img.save(a.output)
    print(f"{a.output}: {W}x{H}", file=sys.stderr)


if __name__ == "__main__":
    main()
