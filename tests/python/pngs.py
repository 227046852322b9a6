"""A grey-level PNG writer for the tests (numpy + zlib: no imaging library needed)."""
import struct
import zlib

import numpy as np


def write_png(path, grey):
    """Writes a 2-D array of 0..255 as an 8-bit grey PNG."""
    grey = np.asarray(grey)
    h, w = grey.shape

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    raw = b"".join(b"\x00" + grey[y].astype(np.uint8).tobytes() for y in range(h))
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) +
                     chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))
