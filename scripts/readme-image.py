#!/usr/bin/env python3
"""Make the README's picture from the demo's boundary.png: shrink it by a whole factor (the mean
of each factor x factor block) until it is at most --max-width pixels wide, and write it as an
RGB PNG. Only the standard library: `make readme-image` runs it after `make demo`.

    python3 scripts/readme-image.py out/trunk-3-tendons/boundary.png docs/img/trunk-3-tendons-boundary.png

Reads 8-bit, non-interlaced RGB or RGBA PNGs (what softreach's plots write).
"""

import argparse
import math
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        sys.exit(f"{path}: not a PNG file")
    pos, idat, header = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    if header is None:
        sys.exit(f"{path}: no IHDR chunk")
    width, height, depth, colour, _, _, interlace = header
    channels = {2: 3, 6: 4}.get(colour)
    if depth != 8 or channels is None or interlace != 0:
        sys.exit(f"{path}: only 8-bit non-interlaced RGB or RGBA PNGs are supported")
    raw = zlib.decompress(b"".join(idat))
    stride = width * channels
    rows, prev, at = [], bytearray(stride), 0
    for _ in range(height):
        kind, line = raw[at], bytearray(raw[at + 1 : at + 1 + stride])
        at += 1 + stride
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if kind == 1:
                line[i] = (line[i] + a) & 0xFF
            elif kind == 2:
                line[i] = (line[i] + b) & 0xFF
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 0xFF
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 0xFF
        rows.append(line)
        prev = line
    # Drop alpha by compositing on white.
    if channels == 4:
        rgb_rows = []
        for line in rows:
            out = bytearray(width * 3)
            for x in range(width):
                r, g, b, alpha = line[4 * x : 4 * x + 4]
                for k, v in enumerate((r, g, b)):
                    out[3 * x + k] = (v * alpha + 255 * (255 - alpha) + 127) // 255
            rgb_rows.append(out)
        rows = rgb_rows
    return width, height, rows


def shrink(width, height, rows, factor):
    w, h = width // factor, height // factor
    out = []
    n = factor * factor
    for y in range(h):
        block = rows[y * factor : (y + 1) * factor]
        line = bytearray(w * 3)
        for x in range(w):
            for k in range(3):
                s = 0
                for r in block:
                    base = 3 * x * factor + k
                    s += sum(r[base + 3 * j] for j in range(factor))
                line[3 * x + k] = (s + n // 2) // n
        out.append(line)
    return w, h, out


def write_png(path, width, height, rows):
    def chunk(kind, body):
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)

    # Filter "up" on every row: the plots have large flat areas.
    raw, prev = bytearray(), bytearray(width * 3)
    for line in rows:
        raw.append(2)
        raw.extend((line[i] - prev[i]) & 0xFF for i in range(len(line)))
        prev = line
    png = b"\x89PNG\r\n\x1a\n"
    png += chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(bytes(raw), 9))
    png += chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--max-width", type=int, default=1000)
    args = ap.parse_args()
    width, height, rows = read_png(args.src)
    factor = max(1, math.ceil(width / args.max_width))
    if factor > 1:
        width, height, rows = shrink(width, height, rows, factor)
    write_png(args.dst, width, height, rows)
    print(f"wrote {args.dst}: {width} x {height} px (1/{factor} of {args.src})")


if __name__ == "__main__":
    main()
