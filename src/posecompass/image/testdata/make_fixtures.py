#!/usr/bin/python3
"""Regenerates the image module's test fixtures in this folder.

Needs Debian's python3-skimage (and so numpy and scipy); a development tool
only, the tests just read what it wrote:

  ssim_cases.json   small deterministic float32 image pairs and scikit-image's
                    SSIM of each (mean, and the full map for some);
  npy_*.npy         arrays saved by numpy, to compare WriteNpy's bytes with;
  png_*.png         PNGs of every colour type and bit depth (written here with
                    zlib, so no imaging library is needed), whose samples follow
                    SampleValue() below, mirrored in image_io_test.cc.

Run it from anywhere: /usr/bin/python3 make_fixtures.py
"""
import json
import os
import struct
import zlib

import numpy as np
import skimage
from skimage.metrics import structural_similarity

HERE = os.path.dirname(os.path.abspath(__file__))


def ssim(a, b, full=False):
    # float64 inputs, as the C++ side computes in double from float samples.
    return structural_similarity(a.astype(np.float64), b.astype(np.float64),
                                 gaussian_weights=True, sigma=1.5,
                                 use_sample_covariance=False, data_range=1,
                                 full=full)


def float32_text(values):
    """JSON array of float32 samples, each as its shortest float32 decimal:
    parsed as a double and rounded to float it gives the sample back."""
    return "[" + ",".join(np.format_float_positional(v, unique=True, trim="-")
                          for v in values.ravel()) + "]"


def ssim_cases():
    rng = np.random.default_rng(20240611)
    cases = []

    def add(name, a, b, keep_map=False):
        a = a.astype(np.float32)
        b = b.astype(np.float32)
        value, smap = ssim(a, b, full=True)
        case = {"name": name, "width": int(a.shape[1]), "height": int(a.shape[0]),
                "a": float32_text(a),
                "b": float32_text(b),
                "ssim": float(value)}
        if keep_map:
            case["map"] = [float(v) for v in smap.ravel()]
        cases.append(case)

    # Independent uniform noise: low SSIM.
    add("noise_16x13", rng.random((13, 16)), rng.random((13, 16)), keep_map=True)
    # The smallest size the window allows.
    add("noise_11x11", rng.random((11, 11)), rng.random((11, 11)))
    # A smooth image and a noisy, shifted, contrast-changed copy: mid SSIM.
    y, x = np.mgrid[0:24, 0:32]
    smooth = 0.5 + 0.3 * np.sin(x / 4.0) * np.cos(y / 5.0)
    add("smooth_vs_noisy_32x24", smooth,
        np.clip(0.8 * smooth + 0.1 + 0.05 * rng.standard_normal(smooth.shape), 0, 1))
    # Nearly identical: high SSIM, sensitive to the variance terms.
    base = rng.random((20, 27))
    add("near_identical_27x20", base, base + 1e-3 * rng.standard_normal(base.shape))
    # Dark, low-contrast images where C1 and C2 dominate.
    add("dark_19x15", 0.02 * rng.random((15, 19)), 0.02 * rng.random((15, 19)))
    # A step edge moved by one pixel, as two close views of a boundary.
    step = (x >= 15).astype(np.float64) * 0.7 + 0.1
    add("step_shift_32x24", step, np.roll(step, 1, axis=1), keep_map=True)
    return cases


def write_ssim_cases():
    cases = ssim_cases()
    # The sample arrays are pre-formatted JSON text: put them in as placeholders.
    arrays = {}
    for i, case in enumerate(cases):
        for key in ("a", "b"):
            marker = "@%d%s@" % (i, key)
            arrays[marker] = case[key]
            case[key] = marker
    text = json.dumps({"generator": "make_fixtures.py",
                       "skimage_version": skimage.__version__,
                       "call": "structural_similarity(a, b, gaussian_weights=True, sigma=1.5, "
                               "use_sample_covariance=False, data_range=1) on float64",
                       "cases": cases}, indent=None, separators=(",", ":"))
    for marker, array in arrays.items():
        text = text.replace('"%s"' % marker, array)
    with open(os.path.join(HERE, "ssim_cases.json"), "w") as f:
        f.write(text + "\n")


def write_npy_references():
    np.save(os.path.join(HERE, "npy_3x2x3.npy"),
            (np.arange(18, dtype=np.float32).reshape(2, 3, 3) / 8 - 1))
    np.save(os.path.join(HERE, "npy_5x4.npy"),
            (np.arange(20, dtype=np.float32).reshape(4, 5) * 0.25))


# --- PNG fixtures -----------------------------------------------------------

def sample_value(x, y, c, max_value):
    """The stored sample at (x, y, channel c): mirrored in image_io_test.cc."""
    return (x * 7919 + y * 1543 + c * 331 + (x * y) % 3) % (max_value + 1)


def chunk(kind, data):
    body = kind + data
    return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xffffffff)


def pack_row(samples, bit_depth):
    if bit_depth == 16:
        return b"".join(struct.pack(">H", s) for s in samples)
    if bit_depth == 8:
        return bytes(samples)
    out = bytearray()
    per_byte = 8 // bit_depth
    for i in range(0, len(samples), per_byte):
        byte = 0
        group = samples[i:i + per_byte]
        for j, s in enumerate(group):
            byte |= s << (8 - bit_depth * (j + 1))
        out.append(byte)
    return bytes(out)


ADAM7 = [(0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4),
         (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2)]


def image_data(rows, width, height, bit_depth, channels, interlaced):
    """rows[y][x] is a list of channel samples; returns the filtered stream."""
    raw = bytearray()
    if not interlaced:
        passes = [(0, 0, 1, 1)]
    else:
        passes = ADAM7
    for x0, y0, dx, dy in passes:
        xs = list(range(x0, width, dx))
        ys = list(range(y0, height, dy))
        if not xs or not ys:
            continue
        for y in ys:
            samples = [s for x in xs for s in rows[y][x]]
            raw.append(0)  # filter type None
            raw += pack_row(samples, bit_depth)
    return bytes(raw)


def write_png(name, width, height, bit_depth, color_type, interlaced=False,
              palette=None, trns=None):
    channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}[color_type]
    max_value = (1 << bit_depth) - 1
    if color_type == 3:
        max_value = len(palette) - 1
    rows = [[[sample_value(x, y, c, max_value) for c in range(channels)]
             for x in range(width)] for y in range(height)]
    png = b"\x89PNG\r\n\x1a\n"
    png += chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bit_depth,
                                      color_type, 0, 0, 1 if interlaced else 0))
    if palette is not None:
        png += chunk(b"PLTE", b"".join(bytes(rgb) for rgb in palette))
    if trns is not None:
        png += chunk(b"tRNS", trns)
    png += chunk(b"IDAT", zlib.compress(
        image_data(rows, width, height, bit_depth, channels, interlaced), 9))
    png += chunk(b"IEND", b"")
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(png)


def write_pngs():
    write_png("png_gray8.png", 7, 5, 8, 0)
    write_png("png_gray16.png", 7, 5, 16, 0)
    write_png("png_gray1.png", 11, 3, 1, 0)
    write_png("png_gray4_interlaced.png", 9, 10, 4, 0, interlaced=True)
    write_png("png_gray_alpha8.png", 6, 4, 8, 4)
    write_png("png_gray_alpha16.png", 6, 4, 16, 4)
    write_png("png_rgb8.png", 5, 6, 8, 2)
    write_png("png_rgb16_interlaced.png", 10, 9, 16, 2, interlaced=True)
    write_png("png_rgba8.png", 4, 3, 8, 6)
    write_png("png_rgba16.png", 4, 3, 16, 6)
    # Palette entry i = (17 i, 255 - 9 i, (i * 41) % 256); alpha of the first
    # four entries from tRNS (others opaque).
    palette = [(17 * i, 255 - 9 * i, (i * 41) % 256) for i in range(12)]
    write_png("png_palette8.png", 6, 5, 8, 3, palette=palette, trns=bytes([0, 64, 128, 192]))


if __name__ == "__main__":
    write_ssim_cases()
    write_npy_references()
    write_pngs()
    print("fixtures written to", HERE)
