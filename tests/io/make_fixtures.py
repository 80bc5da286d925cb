"""Write the tiny SEG-Y and GeoTIFF fixtures of the I/O tests, one edge case each.

Run as a script to write them into a directory::

    python tests/io/make_fixtures.py OUTDIR

or call :func:`make_all` (the session fixture in ``conftest.py`` does). Every file is
a few kB; the expected values (line numbers, coordinates, samples) are module constants
and functions here, so tests compare what the readers return against what was written.

Edge cases
----------
``cube.sgy``            3-D, inlines 100..104, xlines 200..212 step 2, 64 samples at 4 ms
                        from a 100 ms delay, rotated CDP grid stored with scalar -100,
                        three Ricker reflectors (one dipping), inline-sorted, IEEE float.
``cube_xline.sgy``      the same cube written crossline-sorted.
``cube_unsorted.sgy``   the same cube in a shuffled trace order.
``cube_int16.sgy``      the same cube as 2-byte integers (format 3, amplitudes x 1000).
``cube_bytes_9_21.sgy`` the same cube with inline at byte 9 and crossline at byte 21
                        (bytes 189/193 left zero).
``irregular.sgy``       the cube with missing traces (a corner and a few inside).
``single_inline.sgy``   one inline (102) of the cube.
``line2d.sgy``          a 2-D line: CDP 1..30 at byte 21, inline/xline zero.
``depth.sgy``           depth domain (text header says so), 5 m samples from 1000 m.
``truncated.sgy``       ``cube.sgy`` cut in the middle of its last trace.
``random.sgy``          8 kB of random bytes.
``empty.sgy``           0 bytes.
``short.sgy``           100 bytes (shorter than the 3600-byte header).
``raster_crs.tif``      float32, EPSG:32631, 20 x 30, nodata -9999 with holes.
``raster_nocrs.tif``    uint8, no CRS, no transform.
``multiband.tif``       3 bands uint16, EPSG:4326, nodata 0 with holes.
``random.tif``          random bytes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

# --- the 3-D cube -------------------------------------------------------------------
ILINES = np.arange(100, 105)  # 5 inlines
XLINES = np.arange(200, 213, 2)  # 7 crosslines, step 2
N_SAMPLES = 64
DT_MS = 4.0
DELAY_MS = 100
COORD_SCALAR = -100  # coordinates stored in centimetres
X0, Y0 = 600_000.0, 6_000_000.0  # map position of (ILINES[0], XLINES[0])
BIN_IL, BIN_XL = 25.0, 12.5  # metres between inlines and between crosslines
AZIMUTH_DEG = 30.0  # grid rotation

# --- the 2-D line -------------------------------------------------------------------
CDPS = np.arange(1, 31)
LINE_NS = 40

# --- the depth cube -----------------------------------------------------------------
DEPTH_DZ = 5.0
DEPTH_START = 1000

# --- missing traces of the irregular survey, as (iline, xline) ----------------------
MISSING = [(100, 200), (100, 202), (101, 200), (102, 206), (104, 212)]

# --- rasters ------------------------------------------------------------------------
RASTER_SHAPE = (20, 30)
RASTER_TRANSFORM = (10.0, 0.0, 500_000.0, 0.0, -10.0, 5_700_000.0)  # a, b, c, d, e, f
RASTER_NODATA = -9999.0
RASTER_EPSG = 32631
MULTI_TRANSFORM = (0.01, 0.0, 4.0, 0.0, -0.01, 52.0)

def samples_ms() -> np.ndarray:
    """Two-way times of the cube's samples, ms, shape (N_SAMPLES,)."""
    return DELAY_MS + DT_MS * np.arange(N_SAMPLES)


def cdp_xy(iline, xline):
    """Map coordinates (metres) of the centre of bin (iline, xline) of the cube."""
    iline = np.asarray(iline, dtype=float)
    xline = np.asarray(xline, dtype=float)
    a = np.deg2rad(AZIMUTH_DEG)
    u = (iline - ILINES[0]) * BIN_IL  # along the crossline direction
    v = (xline - XLINES[0]) / 2 * BIN_XL  # along the inline direction
    x = X0 + u * np.cos(a) - v * np.sin(a)
    y = Y0 + u * np.sin(a) + v * np.cos(a)
    # what survives storage as integers with scalar -100
    return np.round(x * 100) / 100, np.round(y * 100) / 100


def ricker(t_ms: np.ndarray, f_hz: float = 25.0) -> np.ndarray:
    """Ricker wavelet of peak frequency ``f_hz`` at times ``t_ms`` (ms)."""
    a = (np.pi * f_hz * t_ms / 1000.0) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


def reflector_twt(iline, xline) -> list[np.ndarray]:
    """Two-way times (ms) of the three reflectors at (iline, xline)."""
    il = np.asarray(iline, dtype=float) - ILINES[0]
    xl = (np.asarray(xline, dtype=float) - XLINES[0]) / 2
    return [
        150.0 + 0 * il + 0 * xl,  # flat
        200.0 + 3.0 * il + 2.0 * xl,  # dipping
        290.0 - 1.5 * xl + 0 * il,  # dipping the other way
    ]


def cube_values() -> np.ndarray:
    """The cube's amplitudes, float32, shape (5, 7, 64) = (iline, xline, twt)."""
    il, xl = np.meshgrid(ILINES, XLINES, indexing="ij")
    t = samples_ms()
    out = np.zeros(il.shape + (t.size,), dtype=np.float64)
    for amp, t0 in zip((1.0, -0.7, 0.5), reflector_twt(il, xl)):
        out += amp * ricker(t[None, None, :] - t0[..., None])
    return out.astype(np.float32)


def line_values() -> np.ndarray:
    """The 2-D line's amplitudes, float32, shape (30, 40) = (cdp, twt)."""
    t = DT_MS * np.arange(LINE_NS)
    t0 = 60.0 + 1.0 * (CDPS - 1)
    return ricker(t[None, :] - t0[:, None]).astype(np.float32)


def line_xy(cdp):
    """Map coordinates of the 2-D line's CDPs (stored with scalar -10)."""
    cdp = np.asarray(cdp, dtype=float)
    return 400_000.0 + 12.5 * (cdp - 1), 6_100_000.0 + 5.0 * (cdp - 1)


def depth_samples() -> np.ndarray:
    """Depths (m) of the depth cube's samples, shape (N_SAMPLES,)."""
    return DEPTH_START + DEPTH_DZ * np.arange(N_SAMPLES)


# --- SEG-Y writing ------------------------------------------------------------------
def _write_segy(path, traces, headers, *, interval_us, delay, text, fmt=5,
                measurement_system=1):
    """Write an unstructured SEG-Y with ``segyio.create`` (``tracecount`` spec)."""
    import segyio

    traces = np.asarray(traces)
    spec = segyio.spec()
    spec.format = fmt
    spec.samples = np.arange(traces.shape[1])
    spec.tracecount = traces.shape[0]
    spec.sorting = None
    with segyio.create(str(path), spec) as f:
        f.text[0] = segyio.tools.create_text_header(text)
        f.bin.update({
            segyio.BinField.Interval: interval_us,
            segyio.BinField.Samples: traces.shape[1],
            segyio.BinField.Format: fmt,
            segyio.BinField.MeasurementSystem: measurement_system,
        })
        for i, (tr, hd) in enumerate(zip(traces, headers)):
            h = {
                segyio.TraceField.TRACE_SEQUENCE_FILE: i + 1,
                segyio.TraceField.TRACE_SAMPLE_INTERVAL: interval_us,
                segyio.TraceField.TRACE_SAMPLE_COUNT: traces.shape[1],
                segyio.TraceField.DelayRecordingTime: delay,
            }
            h.update(hd)
            f.header[i] = h
            f.trace[i] = tr


def _cube_traces(order="iline", *, iline_byte=189, xline_byte=193, drop=()):
    vals = cube_values()
    _il, _xl = np.meshgrid(ILINES, XLINES, indexing="ij")
    ii, jj = np.meshgrid(np.arange(ILINES.size), np.arange(XLINES.size), indexing="ij")
    if order == "iline":
        idx = list(zip(ii.ravel(), jj.ravel()))
    elif order == "xline":
        idx = list(zip(ii.T.ravel(), jj.T.ravel()))
    elif order == "shuffled":
        idx = list(zip(ii.ravel(), jj.ravel()))
        rng = np.random.default_rng(7)
        idx = [idx[k] for k in rng.permutation(len(idx))]
    else:  # pragma: no cover
        raise ValueError(order)
    traces, headers = [], []
    for i, j in idx:
        if (ILINES[i], XLINES[j]) in drop:
            continue
        x, y = cdp_xy(ILINES[i], XLINES[j])
        traces.append(vals[i, j])
        headers.append({
            iline_byte: int(ILINES[i]),
            xline_byte: int(XLINES[j]),
            181: round(float(x) * 100),
            185: round(float(y) * 100),
            71: COORD_SCALAR,
        })
    return np.array(traces), headers


CUBE_TEXT = {1: "HORIZON TEST CUBE", 2: "INLINE BYTE 189 CROSSLINE BYTE 193",
             3: "CDP X BYTE 181 CDP Y BYTE 185 SCALAR -100", 4: "TIME DOMAIN TWT MS"}


def make_segy(outdir) -> dict[str, Path]:
    """Write every SEG-Y fixture into ``outdir``; return {name: path}."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    common = {"interval_us": int(DT_MS * 1000), "delay": DELAY_MS, "text": CUBE_TEXT}

    for name, order in [("cube", "iline"), ("cube_xline", "xline"),
                        ("cube_unsorted", "shuffled")]:
        tr, hd = _cube_traces(order)
        paths[name] = out / f"{name}.sgy"
        _write_segy(paths[name], tr, hd, **common)

    tr, hd = _cube_traces("iline")
    paths["cube_int16"] = out / "cube_int16.sgy"
    _write_segy(paths["cube_int16"], np.round(tr * 1000).astype(np.int16), hd,
                fmt=3, **common)

    tr, hd = _cube_traces("iline", iline_byte=9, xline_byte=21)
    paths["cube_bytes_9_21"] = out / "cube_bytes_9_21.sgy"
    _write_segy(paths["cube_bytes_9_21"], tr, hd, **common)

    tr, hd = _cube_traces("iline", drop=MISSING)
    paths["irregular"] = out / "irregular.sgy"
    _write_segy(paths["irregular"], tr, hd, **common)

    tr, hd = _cube_traces("iline")
    keep = [k for k, h in enumerate(hd) if h[189] == 102]
    paths["single_inline"] = out / "single_inline.sgy"
    _write_segy(paths["single_inline"], tr[keep], [hd[k] for k in keep], **common)

    # 2-D line
    x, y = line_xy(CDPS)
    hd = [{21: int(c), 181: round(xx * 10), 185: round(yy * 10), 71: -10}
          for c, xx, yy in zip(CDPS, x, y)]
    paths["line2d"] = out / "line2d.sgy"
    _write_segy(paths["line2d"], line_values(), hd, interval_us=int(DT_MS * 1000),
                delay=0, text={1: "HORIZON TEST 2-D LINE", 2: "CDP BYTE 21"})

    # depth cube
    tr, hd = _cube_traces("iline")
    paths["depth"] = out / "depth.sgy"
    _write_segy(paths["depth"], tr, hd, interval_us=int(DEPTH_DZ * 1000),
                delay=DEPTH_START,
                text={1: "HORIZON TEST DEPTH CUBE", 2: "DOMAIN: DEPTH", 3: "UNITS METRES"})

    # broken files
    cube = paths["cube"].read_bytes()
    paths["truncated"] = out / "truncated.sgy"
    paths["truncated"].write_bytes(cube[: len(cube) - N_SAMPLES * 2])
    paths["random"] = out / "random.sgy"
    paths["random"].write_bytes(np.random.default_rng(3).bytes(8192))
    paths["empty"] = out / "empty.sgy"
    paths["empty"].write_bytes(b"")
    paths["short"] = out / "short.sgy"
    paths["short"].write_bytes(b"C 1 " + b" " * 96)
    return paths


# --- hand-written SEG-Y (struct / NumPy, no SEG-Y library) ---------------------------
#: NumPy type codes of the sample formats (3-byte formats and IBM are special-cased)
RAW_FORMAT_CODES = {2: "i4", 3: "i2", 4: "f4", 5: "f4", 6: "f8", 8: "i1", 9: "i8",
                    10: "u4", 11: "u2", 12: "u8", 16: "u1"}


def float_to_ibm(values) -> np.ndarray:
    """IBM single-precision words (uint32) of ``values``, exactly for values with <= 24
    significant bits (pure Python, independent of the reader's conversion)."""
    out = []
    for v in np.asarray(values, dtype=np.float64).ravel():
        if v == 0:
            out.append(0)
            continue
        sign = 0x80000000 if v < 0 else 0
        a = abs(float(v))
        e = 64
        while a >= 1.0:
            a /= 16.0
            e += 1
        while a < 1.0 / 16.0:
            a *= 16.0
            e -= 1
        m = round(a * 2**24)
        if m >= 2**24:  # rounding carried into a new hex digit
            m //= 16
            e += 1
        out.append(sign | (e << 24) | m)
    return np.array(out, dtype=np.uint64).astype(np.uint32).reshape(np.shape(values))


def encode_samples(values, fmt: int, endian: str = ">") -> bytes:
    """The bytes of ``values`` (n, ns) stored in SEG-Y sample format ``fmt``."""
    v = np.asarray(values)
    if fmt == 1:
        return float_to_ibm(v).astype(endian + "u4").tobytes()
    if fmt in (7, 15):
        iv = np.asarray(v, dtype=np.int64).ravel() & 0xFFFFFF
        order = "big" if endian == ">" else "little"
        return b"".join(int(x).to_bytes(3, order) for x in iv)
    return v.astype(endian + RAW_FORMAT_CODES[fmt]).tobytes()


def write_raw_segy(path, values, headers: dict, *, fmt: int = 5, endian: str = ">",
                   interval_us: int = 4000, trace_interval_us: int | None = None,
                   ext_texts=(), ext_count_word: int | None = None, n_add_headers: int = 0,
                   revision: tuple[int, int] = (1, 0), byte_order_word: bool = False,
                   bin_ns: int | None = None, ext_ns: int = 0, text: str = "C 1 RAW",
                   trace_ns: bool = True, tail: bytes = b"") -> Path:
    """Write a SEG-Y byte by byte with ``struct``.

    ``values`` (n, ns) are the samples; ``headers`` maps a trace-header first byte to
    n values (4-byte words, except the 2-byte fields 71, 109, 115, 117, 215);
    ``ext_texts`` are extended textual headers (strings, ASCII) and
    ``ext_count_word`` what bytes 3505-3506 say (default: their number). ``tail`` is
    appended after the traces (to make sizes disagree).
    """
    import struct

    values = np.asarray(values)
    n, ns = values.shape
    e = endian
    two = {71, 109, 115, 117, 215}
    binh = bytearray(400)
    struct.pack_into(e + "h", binh, 16, interval_us)
    struct.pack_into(e + "H", binh, 20, ns if bin_ns is None else bin_ns)
    struct.pack_into(e + "h", binh, 24, fmt)
    struct.pack_into(e + "h", binh, 54, 1)
    struct.pack_into(e + "i", binh, 68, ext_ns)
    if byte_order_word:
        struct.pack_into(e + "I", binh, 96, 0x01020304)
    binh[300], binh[301] = revision
    struct.pack_into(e + "h", binh, 304,
                     len(ext_texts) if ext_count_word is None else ext_count_word)
    struct.pack_into(e + "h", binh, 306, n_add_headers)
    out = bytearray(text.ljust(3200).encode("cp037"))
    out += binh
    for t in ext_texts:
        out += t.ljust(3200).encode("ascii")
    tr_dt = interval_us if trace_interval_us is None else trace_interval_us
    for i in range(n):
        h = bytearray(240 * (1 + n_add_headers))
        if trace_ns:
            struct.pack_into(e + "H", h, 114, ns)
        struct.pack_into(e + "h", h, 116, tr_dt)
        struct.pack_into(e + "i", h, 0, i + 1)
        for byte, vals in headers.items():
            struct.pack_into(e + ("h" if byte in two else "i"), h, byte - 1, int(vals[i]))
        out += h
        out += encode_samples(values[i : i + 1], fmt, e)
    out += tail
    path = Path(path)
    path.write_bytes(bytes(out))
    return path


def raw_grid(ilines, xlines, ns: int = 6, *, offsets=(0,), scale: float = 1.0):
    """Values and headers of a small grid, inline-major (then offset fastest).

    Sample k of trace (il, xl, off) is ``scale * (il * 100 + xl + 7 * k + off)``
    (integers, so every format holds them exactly); returns (values (n, ns), headers).
    """
    rows, hd = [], {189: [], 193: [], 181: [], 185: [], 71: [], 37: []}
    for il in ilines:
        for xl in xlines:
            for off in offsets:
                rows.append(scale * (il * 100 + xl + 7 * np.arange(ns) + off))
                hd[189].append(il)
                hd[193].append(xl)
                hd[181].append(1000 * il)
                hd[185].append(10 * xl)
                hd[71].append(1)
                hd[37].append(off)
    return np.array(rows, dtype=np.float64), hd


def raster_values() -> np.ndarray:
    """The float raster's values (float32, shape (20, 30)), NaN where nodata."""
    r, c = np.mgrid[0 : RASTER_SHAPE[0], 0 : RASTER_SHAPE[1]]
    v = (100.0 + 2.0 * r + np.sin(c / 3.0) * 10.0).astype(np.float32)
    v[2:5, 3:7] = np.nan
    v[-1, -1] = np.nan
    return v


def multiband_values() -> np.ndarray:
    """The multi-band raster (uint16, shape (3, 8, 10)); 0 is nodata."""
    b, r, c = np.mgrid[0:3, 0:8, 0:10]
    v = (1000 * (b + 1) + 10 * r + c).astype(np.uint16)
    v[:, 0, 0] = 0
    v[1, 4, 5] = 0
    return v


def make_geotiff(outdir) -> dict[str, Path]:
    """Write every GeoTIFF fixture into ``outdir``; return {name: path}."""
    import warnings

    import rasterio
    from affine import Affine
    from rasterio.crs import CRS

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}

    v = raster_values()
    paths["raster_crs"] = out / "raster_crs.tif"
    with rasterio.open(paths["raster_crs"], "w", driver="GTiff", width=v.shape[1],
                       height=v.shape[0], count=1, dtype="float32",
                       crs=CRS.from_epsg(RASTER_EPSG),
                       transform=Affine(*RASTER_TRANSFORM), nodata=RASTER_NODATA) as dst:
        dst.write(np.where(np.isnan(v), RASTER_NODATA, v).astype(np.float32), 1)

    paths["raster_nocrs"] = out / "raster_nocrs.tif"
    u8 = (np.arange(12 * 16).reshape(12, 16) % 251).astype(np.uint8)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # NotGeoreferencedWarning
        with rasterio.open(paths["raster_nocrs"], "w", driver="GTiff", width=16,
                           height=12, count=1, dtype="uint8") as dst:
            dst.write(u8, 1)

    m = multiband_values()
    paths["multiband"] = out / "multiband.tif"
    with rasterio.open(paths["multiband"], "w", driver="GTiff", width=m.shape[2],
                       height=m.shape[1], count=3, dtype="uint16",
                       crs=CRS.from_epsg(4326), transform=Affine(*MULTI_TRANSFORM),
                       nodata=0) as dst:
        dst.write(m)

    paths["random_tif"] = out / "random.tif"
    paths["random_tif"].write_bytes(np.random.default_rng(5).bytes(4096))
    paths["empty_tif"] = out / "empty.tif"
    paths["empty_tif"].write_bytes(b"")
    return paths


def make_all(outdir) -> dict[str, Path]:
    """Write every fixture into ``outdir``; return {name: path}."""
    paths = make_segy(outdir)
    paths.update(make_geotiff(outdir))
    return paths


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python tests/io/make_fixtures.py OUTDIR", file=sys.stderr)
        return 2
    for name, p in make_all(argv[0]).items():
        print(f"{name:18s} {p} ({p.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
