"""The README's pictures, regenerated from the emulator: ``python -m tools.pictures [NAME ...]``.

* ``demo-DEVICE.png`` for every registered device: the demo, as ``python -m emulator demo
  --device DEVICE --headless`` writes it (vector tubes at 512 x 512, so the page stays light);
* ``shadow-mask-zoom.png``: the demo's spinning square on a coarse shadow mask (0.84 mm dot
  pitch, three times the default's: the triads of a 1280 x 960 render are 4 pixels across),
  cropped and enlarged four times without smoothing, so each gun's own dots show;
* ``teapot-gpu.png``: ``demo --device gpu --scene teapot`` after two refresh periods -- the Newell
  teapot drawn by the SMs' vertex and fragment kernels: the frame buffer through its colour
  table (3-3-2), as a colour monitor would show it (the board's own tube is a green P31);
* ``window-dvst.png``: the window on the storage-tube demo while its picture stands;
* ``painters-failure.png``: the cyclic strips and the piercing pair (``pipeline3d.shapes``) drawn
  on the SMs at 320 x 240, Z-buffer on the left, the painter's depth sort on the right (each
  wrong corner / the wrong half of the pierced triangle shows on the right).

Every picture is deterministic: the same command writes the same bytes (but for the window's
status line, which shows the wall-clock frame rate).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from emulator import registry

IMAGES = Path(__file__).resolve().parent.parent / "docs" / "images"
VECTOR_TUBE_PX = 512


def demo_picture(device: str, directory: Path = IMAGES) -> Path:
    from emulator.demo import run_demo
    from emulator.images import save_image
    from emulator.machine import Machine

    board = registry.entry(device).board_class()
    size = {} if not board.has_program_counter else {"width": VECTOR_TUBE_PX, "height": VECTOR_TUBE_PX}
    m = run_demo(Machine(device=device, **size), frames=120)
    m.settle(m.time_ns + 5_000_000_000)      # as the demo command: the last change on the screen
    return Path(save_image(Path(directory) / f"demo-{device}.png", m.screen))


def shadow_mask_zoom() -> Path:
    from emulator.demo import run_demo
    from emulator.images import save_image
    from emulator.machine import Machine

    m = run_demo(Machine(device="shadow-mask", dot_pitch_mm=0.84), frames=30)
    img = m.screen
    # the spinner's corner: display units (700..860, 240..420) on the centred 960-pixel square
    side = img.shape[0]
    col0 = (img.shape[1] - side) // 2
    x0, y0 = col0 + 700 * side // 1024, (1023 - 420) * side // 1024
    crop = img[y0:y0 + 80, x0:x0 + 160]
    return Path(save_image(IMAGES / "shadow-mask-zoom.png", np.kron(crop, np.ones((4, 4, 1), dtype=np.uint8))))


def teapot_picture(directory: Path = IMAGES) -> Path:
    from emulator.demo import run_demo
    from emulator.images import save_image
    from emulator.machine import Machine

    m = run_demo(Machine(device="gpu"), frames=2, scene="teapot")
    fb = m.framebuffer                  # what the SMs wrote, through the colour table (3-3-2)
    rgb = fb.rgb_rows(range(fb.height), fb.draw_buffer if fb.swap_pending else fb.displayed)
    return Path(save_image(Path(directory) / "teapot-gpu.png", np.rint(np.asarray(rgb) * 255).astype(np.uint8)))


def painters_failure(directory: Path = IMAGES) -> Path:
    """Z-buffer | painter's, on the SMs, for the notes' two failure cases (one row each)."""
    from devices.sm.config import SMConfig
    from devices.sm.gpu import GPU
    from emulator.images import save_image
    from firmware.pipeline3d import Lighting, Material, Mesh, PointLight, perspective
    from firmware.pipeline3d.shapes import cyclic_strips, piercing_pair
    from firmware.sm.pipeline3d import ColourTarget, FragmentOps, SMPipeline3D

    w, h = 320, 240
    v, f, c = cyclic_strips()
    unlit = Material(ka=1.0, kd=0.0, ks=0.0)
    meshes = [Mesh(v, f, colours=c), Mesh(*piercing_pair(), colours=[(0.9, 0.6, 0.2), (0.3, 0.6, 0.95)],
                                          material=unlit)]
    lights = Lighting(ambient=(0.35, 0.35, 0.35), lights=[PointLight((2, 3, 2))])
    rows = []
    for mesh in meshes:
        row = []
        for painter in (False, True):
            gpu = GPU(SMConfig(), n_sms=2, memory=1 << 21)
            pipe = SMPipeline3D(gpu, 4 * w * h, gpu.dram.size - 4 * w * h)
            ops = FragmentOps(depth_func="always", depth_write=False) if painter else FragmentOps()
            pipe.render(mesh, np.eye(4), perspective(55, w / h, 0.5, 20), w, h, lights, target=ColourTarget(0, 4 * w, "rgba"),
                        ops=ops, order="painter" if painter else "submission", cull=False)
            px = gpu.dram.words[:w * h].reshape(h, w)
            row.append(np.stack([(px >> (8 * k)) & 255 for k in range(3)], axis=-1).astype(np.uint8))
        gap = np.full((h, 4, 3), 255, dtype=np.uint8)
        rows.append(np.concatenate([row[0], gap, row[1]], axis=1))
    img = np.concatenate([rows[0], np.full((4, rows[0].shape[1], 3), 255, dtype=np.uint8), rows[1]], axis=0)
    return Path(save_image(Path(directory) / "painters-failure.png", img))


def window_dvst(directory: Path = IMAGES) -> Path:
    """The window on the storage-tube demo, 80 refresh periods in (1.33 s): the picture stands
    between two of the paced spinner's erases (``emulator.demo``)."""
    from emulator.machine import Machine
    from emulator.window import run_demo_window

    path = Path(directory) / "window-dvst.png"
    run_demo_window([Machine(device="dvst")], demo_frames=120, frames=80, headless=True, screenshot=str(path))
    return path


PICTURES = {"shadow-mask-zoom": shadow_mask_zoom, "teapot-gpu": teapot_picture, "painters-failure": painters_failure,
            "window-dvst": window_dvst}


def main(argv=None) -> int:
    names = list(sys.argv[1:] if argv is None else argv) or [*registry.names(), *PICTURES]
    for name in names:
        path = PICTURES[name]() if name in PICTURES else demo_picture(name)
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
