"""Render self-check: can SAPIEN create a scene and render a camera on this machine?

Run as ``python -m mopor_maniskill.selfcheck`` (set-up does) or ``mopor selfcheck``. On failure
it names the missing piece: the Vulkan loader (``libvulkan1``), a Vulkan driver (Mesa
``mesa-vulkan-drivers``; lavapipe needs Mesa >= 24.3 for ``VK_KHR_external_semaphore_fd``),
or SAPIEN itself.
"""

from __future__ import annotations

import ctypes.util
import glob
import re
import subprocess
import sys

import numpy as np

MIN_MESA = (24, 3)


def _mesa_version() -> tuple[int, int] | None:
    try:
        out = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "mesa-vulkan-drivers"],
                             capture_output=True, text=True, timeout=10, check=False).stdout
    except (OSError, subprocess.TimeoutExpired):
        return None
    m = re.match(r"(?:\d+:)?(\d+)\.(\d+)", out.strip())
    return (int(m.group(1)), int(m.group(2))) if m else None


def diagnose() -> list[str]:
    """Problems found with the Vulkan stack, as human-readable lines (empty = looks fine)."""
    problems = []
    if ctypes.util.find_library("vulkan") is None:
        problems.append("the Vulkan loader libvulkan.so.1 is missing: apt-get install libvulkan1")
    icds = glob.glob("/usr/share/vulkan/icd.d/*.json") + glob.glob("/etc/vulkan/icd.d/*.json")
    if not icds:
        problems.append("no Vulkan driver (ICD) is installed: apt-get install mesa-vulkan-drivers (Mesa >= 24.3)")
    v = _mesa_version()
    if v is not None and v < MIN_MESA:
        problems.append(
            f"mesa-vulkan-drivers {v[0]}.{v[1]} is older than {MIN_MESA[0]}.{MIN_MESA[1]}: lavapipe lacks "
            "VK_KHR_external_semaphore_fd; on Debian 12 install it from bookworm-backports "
            "(scripts/setup.sh does this)")
    return problems


def render_check() -> tuple[int, int]:
    """Render one frame of a tiny scene; returns the image (height, width)."""
    import sapien  # here, not at the top: a SAPIEN that fails to import is one of the failures reported

    scene = sapien.Scene()
    scene.set_ambient_light([0.5, 0.5, 0.5])
    b = scene.create_actor_builder()
    b.add_box_visual(half_size=[0.2, 0.2, 0.2], material=sapien.render.RenderMaterial(base_color=[1, 0, 0, 1]))
    b.build_static(name="box")
    cam = scene.add_camera("cam", 64, 64, 1.0, 0.01, 10.0)
    cam.entity.set_pose(sapien.Pose(p=[-1.5, 0, 0]))
    scene.update_render()
    cam.take_picture()
    rgba = cam.get_picture("Color")
    img = np.asarray(rgba)
    if img.size == 0 or float(img[..., :3].max()) <= 0.0:
        raise RuntimeError("SAPIEN rendered an empty image")
    return img.shape[0], img.shape[1]


def main(argv: list[str] | None = None) -> int:
    problems = diagnose()
    try:
        h, w = render_check()
    except Exception as exc:  # noqa: BLE001  (report every cause we know of, then the renderer's own words)
        print("mopor selfcheck: FAILED to render with SAPIEN.", file=sys.stderr)
        for p in problems or ["(no missing package detected)"]:
            print(f"  - {p}", file=sys.stderr)
        print(f"  SAPIEN said: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    for p in problems:
        print(f"mopor selfcheck: warning: {p}")
    print(f"mopor selfcheck: ok (SAPIEN rendered a {w}x{h} frame on the CPU)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
