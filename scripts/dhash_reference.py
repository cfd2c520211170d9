#!/usr/bin/python3
"""Pillow-based reference for robus' dHash (lib/image/dhash.h).

Reproduces the Python `imagehash` library's ``dhash(image, hash_size=8)``
(imagehash is not packaged in Debian) with Pillow only:

    Image.open(path).convert('L').resize((9, 8), Image.LANCZOS)
    bit = pixel[row][col + 1] > pixel[row][col]   (8 rows x 8 comparisons)

bits row-major, first bit most significant, printed as 16 lowercase hex digits.

Modes
  dhash_reference.py FILE...                      print "hex  path" per file
  dhash_reference.py --extract-plus MHA OUTDIR [--count N]
                                                  extract N frames, evenly spread,
                                                  from a PLUS sequence metafile as
                                                  8-bit grey PNGs (compress level 9)
  dhash_reference.py --make-synthetic OUTDIR     write the small synthetic fixtures
                                                  (RGB, RGBA, palette, 16-bit, JPEG, ...)
  dhash_reference.py --bench FILE... [--seconds S]
                                                  timing, JSON on stdout
"""
import argparse
import json
import os
import struct
import sys
import time
import zlib

from PIL import Image, __version__ as PIL_VERSION

HASH_SIZE = 8
LANCZOS = getattr(Image, "Resampling", Image).LANCZOS


def dhash_image(image):
    """imagehash.dhash(image, hash_size=8) as an int."""
    small = image.convert("L").resize((HASH_SIZE + 1, HASH_SIZE), LANCZOS)
    px = small.load()
    value = 0
    for row in range(HASH_SIZE):
        for col in range(HASH_SIZE):
            value = (value << 1) | (1 if px[col + 1, row] > px[col, row] else 0)
    return value


def to_hex(value):
    return "%016x" % value


def dhash_file(path):
    with Image.open(path) as im:
        return dhash_image(im)


def read_metaimage(path):
    """Return (width, height, frames, bytes) of a MET_UCHAR MetaImage/PLUS sequence."""
    with open(path, "rb") as f:
        data = f.read()
    header = {}
    pos = 0
    while True:
        end = data.index(b"\n", pos)
        line = data[pos:end].decode("latin-1").strip()
        pos = end + 1
        if "=" in line:
            key, value = (s.strip() for s in line.split("=", 1))
            header[key] = value
            if key == "ElementDataFile":
                break
    if header.get("ElementDataFile") != "LOCAL":
        sys.exit("%s: only ElementDataFile = LOCAL is supported" % path)
    if header.get("ElementType", "MET_UCHAR") != "MET_UCHAR":
        sys.exit("%s: only MET_UCHAR is supported" % path)
    dims = [int(v) for v in header["DimSize"].split()]
    width, height = dims[0], dims[1]
    frames = dims[2] if len(dims) > 2 else 1
    payload = data[pos:]
    if header.get("CompressedData", "False").lower() == "true":
        payload = zlib.decompressobj().decompress(payload)
    need = width * height * frames
    if len(payload) < need:
        sys.exit("%s: pixel data too short (%d < %d)" % (path, len(payload), need))
    return width, height, frames, payload[:need]


def extract_plus(mha, outdir, count):
    width, height, frames, pixels = read_metaimage(mha)
    count = min(count, frames)
    os.makedirs(outdir, exist_ok=True)
    if count == 1:
        picks = [0]
    else:
        picks = [round(i * (frames - 1) / (count - 1)) for i in range(count)]
    base = os.path.splitext(os.path.splitext(os.path.basename(mha))[0])[0]
    frame_bytes = width * height
    for index in picks:
        chunk = pixels[index * frame_bytes:(index + 1) * frame_bytes]
        im = Image.frombytes("L", (width, height), chunk)
        out = os.path.join(outdir, "%s_%03d.png" % (base, index))
        im.save(out, compress_level=9)
        print(out)


def _png_chunk(kind, body):
    crc = zlib.crc32(kind + body) & 0xFFFFFFFF
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)


def write_png16(path, rows, colour):
    """Minimal 16-bit PNG writer (grey or RGB) for fixtures Pillow cannot save."""
    height, width = len(rows), len(rows[0]) // (3 if colour else 1)
    raw = b"".join(b"\x00" + struct.pack(">%dH" % len(r), *r) for r in rows)
    ihdr = struct.pack(">IIBBBBB", width, height, 16, 2 if colour else 0, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", ihdr) +
                _png_chunk(b"IDAT", zlib.compress(raw, 9)) + _png_chunk(b"IEND", b""))


def make_synthetic(outdir):
    """Deterministic small fixtures that stress the grey conversion and odd sizes."""
    import random
    rng = random.Random(20240611)
    os.makedirs(outdir, exist_ok=True)
    w, h = 97, 61

    def colour(x, y):
        # smooth structure (so the hash has content) plus a little noise
        r = (x * 255 // (w - 1) + rng.randrange(24)) % 256
        g = (y * 255 // (h - 1) + rng.randrange(24)) % 256
        b = ((x + y) * 3 + rng.randrange(24)) % 256
        return r, g, b

    rgb = Image.new("RGB", (w, h))
    rgb.putdata([colour(x, y) for y in range(h) for x in range(w)])
    rgb.save(os.path.join(outdir, "synthetic_rgb.png"), compress_level=9)

    rgba = Image.new("RGBA", (w, h))
    rgba.putdata([colour(x, y) + (rng.randrange(256),) for y in range(h) for x in range(w)])
    rgba.save(os.path.join(outdir, "synthetic_rgba.png"), compress_level=9)

    pal = rgb.quantize(colors=37, method=Image.MEDIANCUT)
    # transparency makes OpenCV decode it as BGRA; Pillow ignores alpha in P -> L
    pal.save(os.path.join(outdir, "synthetic_palette.png"), compress_level=9, transparency=0)

    rgb.save(os.path.join(outdir, "synthetic_rgb.jpg"), quality=85)

    # 16-bit grey: values straddle 255 (Pillow clips I -> L at 255, it does not scale)
    rows = [[(x * 7 + y * 3 + rng.randrange(40)) % 420 for x in range(w)] for y in range(h)]
    write_png16(os.path.join(outdir, "synthetic_grey16.png"), rows, colour=False)
    # 16-bit RGB: Pillow keeps the high byte of each sample
    rows = [[v for x in range(w) for v in (min(65535, c * 257 + rng.randrange(257)) for c in colour(x, y))]
            for y in range(h)]
    write_png16(os.path.join(outdir, "synthetic_rgb16.png"), rows, colour=True)

    # odd sizes: no resampling at all (9x8), vertical only (9x300), upsampling (5x3)
    for (sw, sh) in ((9, 8), (9, 300), (5, 3), (300, 8)):
        im = Image.new("L", (sw, sh))
        im.putdata([rng.randrange(4) * 60 for _ in range(sw * sh)])
        im.save(os.path.join(outdir, "synthetic_grey_%dx%d.png" % (sw, sh)), compress_level=9)

    with open(os.path.join(outdir, "not_an_image.png"), "w") as f:
        f.write("This is a text file with a .png name; robus must reject it.\n")
    # a PNG cut off in the middle of its image data
    with open(os.path.join(outdir, "synthetic_rgb.png"), "rb") as f:
        data = f.read()
    with open(os.path.join(outdir, "truncated.png"), "wb") as f:
        f.write(data[:len(data) // 2])


def bench(paths, seconds):
    def timed(fn):
        n = 0
        start = time.perf_counter()
        while True:
            fn()
            n += len(paths)
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                return n / elapsed

    def end_to_end():
        for p in paths:
            dhash_file(p)

    decoded = []
    for p in paths:
        with Image.open(p) as im:
            im.load()
            decoded.append(im.copy())

    def in_memory():
        for im in decoded:
            dhash_image(im)

    def decode_only():
        for p in paths:
            with Image.open(p) as im:
                im.load()

    result = {
        "pillow_version": PIL_VERSION,
        "files": len(paths),
        "end_to_end_frames_per_s": timed(end_to_end),
        "in_memory_hashes_per_s": timed(in_memory),
        "decode_only_frames_per_s": timed(decode_only),
    }
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="*")
    ap.add_argument("--extract-plus", nargs=2, metavar=("MHA", "OUTDIR"))
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--make-synthetic", metavar="OUTDIR")
    ap.add_argument("--bench", action="store_true")
    ap.add_argument("--seconds", type=float, default=2.0)
    args = ap.parse_args()
    if args.extract_plus:
        extract_plus(args.extract_plus[0], args.extract_plus[1], args.count)
        return 0
    if args.make_synthetic:
        make_synthetic(args.make_synthetic)
        return 0
    if not args.files:
        ap.error("no image files given")
    if args.bench:
        bench(args.files, args.seconds)
        return 0
    status = 0
    for p in args.files:
        try:
            print("%s  %s" % (to_hex(dhash_file(p)), p))
        except Exception as e:  # noqa: BLE001 - report and continue
            print("%s: %s" % (p, e), file=sys.stderr)
            status = 2
    return status


if __name__ == "__main__":
    sys.exit(main())
