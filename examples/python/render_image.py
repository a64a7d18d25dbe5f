"""Runs the §4.4 ellipse for 20 s and saves what the renderer draws, top and orbit views.

    python examples/python/render_image.py [OUT_DIR]

The frames are numpy arrays (H, W, 4) of uint8; this file also holds a 20-line PNG writer
(numpy and zlib only) so that no imaging package is needed.
"""

import pathlib
import struct
import sys
import zlib

import numpy as np
import omnibot

SCENE = pathlib.Path(__file__).resolve().parents[2] / "assets" / "scenes" / "paper-ellipse.ron"


def write_png(path, image: np.ndarray) -> None:
    """Writes an (H, W, 3) or (H, W, 4) uint8 array as a PNG."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    h, w, channels = image.shape
    color_type = {3: 2, 4: 6}[channels]
    raw = b"".join(b"\x00" + image[y].tobytes() for y in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(
            ">I", zlib.crc32(kind + data) & 0xFFFFFFFF
        )

    header = struct.pack(">IIBBBBB", w, h, 8, color_type, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header))
        f.write(chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def main() -> None:
    out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    out.mkdir(parents=True, exist_ok=True)
    sim = omnibot.Sim(omnibot.Scene.load(SCENE), duration_s=20.0)
    sim.run()
    for camera in ("top", "orbit"):
        frame = sim.render(1280, 720, camera=camera)
        write_png(out / f"ellipse-{camera}.png", frame)
        print(f"{out / f'ellipse-{camera}.png'}: {frame.shape[1]}x{frame.shape[0]}")


if __name__ == "__main__":
    main()
