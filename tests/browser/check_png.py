#!/usr/bin/env python3
"""Checks that a PNG screenshot is not blank: decodes it with zlib (no PIL needed) and counts
distinct colours and non-white pixels. Usage: check_png.py FILE MIN_COLOURS MIN_NONWHITE_FRACTION.
Prints width, height, colours and the non-white fraction; exits 1 when below the limits."""
import struct
import sys
import zlib


def decode(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit(f"{path}: not a PNG")
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, colour, _, _, interlace = header
    if depth != 8 or colour not in (2, 6) or interlace != 0:
        raise SystemExit(f"{path}: unsupported PNG (depth {depth}, colour type {colour}, interlace {interlace})")
    bpp = 3 if colour == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(height):
        f = raw[i]
        line = bytearray(raw[i + 1 : i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[x] = (line[x] + pred) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, bpp, rows


def main():
    path, min_colours, min_nonwhite = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    width, height, bpp, rows = decode(path)
    colours, nonwhite = set(), 0
    for line in rows:
        for x in range(0, len(line), bpp):
            px = line[x : x + 3]
            colours.add(px)
            if px != b"\xff\xff\xff":
                nonwhite += 1
    frac = nonwhite / (width * height)
    print(f"{path}: {width}x{height}, {len(colours)} colours, {100 * frac:.1f} % non-white")
    if len(colours) < min_colours or frac < min_nonwhite:
        print(f"{path}: looks blank (need >= {min_colours} colours and >= {100 * min_nonwhite:.1f} % non-white)")
        sys.exit(1)


main()
