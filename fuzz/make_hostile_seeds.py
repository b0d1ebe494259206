#!/usr/bin/env python3
"""The hostile seeds of fuzz/corpus/cdr_fuzzer/ and mcap_fuzzer/ (issue 25):
length fields far beyond the input, extreme stamps, and MCAP chunks that
declare or hold far more than they take (zstd RLE blocks: 4 bytes per
128 KiB). One-off, like make_rosbag2_seeds.cc:
    python3 fuzz/make_hostile_seeds.py fuzz/corpus
"""
import pathlib
import struct
import sys


def u32(v):
    return struct.pack("<I", v)


def u64(v):
    return struct.pack("<Q", v)


def cdr_header(sec=1, nsec=2):
    # encapsulation (little endian), stamp, frame_id "" (NUL), padding to 16
    return b"\x00\x01\x00\x00" + struct.pack("<iI", sec, nsec) + u32(1) + b"\0" + b"\0" * 3


def cdr_seeds(out):
    out.mkdir(parents=True, exist_ok=True)
    w = lambda name, sel, b: (out / name).write_bytes(bytes([sel]) + b)
    # Joy: axes (0x20000001 floats), buttons (0x40000001 int32)
    w("joy_axes_count_huge.bin", 2, cdr_header() + u32(0x20000001) + b"\0" * 8)
    w("joy_buttons_count_huge.bin", 2, cdr_header() + u32(0) + u32(0x40000001) + u32(1))
    # Image: height, width, "rgb8", is_bigendian, step, data of 0xFFFFFFF0
    img = cdr_header() + u32(1) + u32(1) + u32(5) + b"rgb8\0" + b"\0" * 3
    img += b"\0" + b"\0" * 3 + u32(3) + u32(0xFFFFFFF0) + b"\1\2\3"
    w("image_data_count_huge.bin", 3, img)
    # CameraInfo: height, width, "plumb_bob", D of 0x20000001 doubles
    info = cdr_header() + u32(4) + u32(4) + u32(10) + b"plumb_bob\0" + b"\0" * 2
    info += u32(0x20000001) + b"\0" * 4 + struct.pack("<d", 0.1)
    w("camera_info_d_count_huge.bin", 4, info)
    # PoseStamped stamped at the ends of int32 seconds
    pose = struct.pack("<7d", 0, 0, 0, 0, 0, 0, 1)
    w("pose_stamp_max.bin", 0, cdr_header(0x7FFFFFFF, 999999999) + pose)
    w("pose_stamp_min.bin", 0, cdr_header(-0x80000000, 0) + pose)


def record(op, content):
    return bytes([op]) + u64(len(content)) + content


def string(s):
    return u32(len(s)) + s


def zstd_zeros(n, declared=None):
    """A zstd frame of n bytes: a raw block with one record of an unknown
    opcode (skipped by readers), then its zero content in RLE blocks of
    128 KiB."""
    head = b"\x80" + u64(n - 9)
    f = b"\x28\xb5\x2f\xfd\xc0\x38" + u64(n if declared is None else declared)
    f += struct.pack("<I", (len(head) << 3) | 0)[:3] + head
    n -= len(head)
    done = 0
    while done < n:
        k = min(128 << 10, n - done)
        done += k
        f += struct.pack("<I", (k << 3) | (1 << 1) | (done == n))[:3] + b"\0"
    return f


def chunk(size, compression, records):
    c = u64(0) + u64(0) + u64(size) + u32(0) + string(compression)
    return record(0x06, c + u64(len(records)) + records)


def mcap(records):
    magic = b"\x89MCAP0\r\n"
    out = magic + record(0x01, string(b"ros2") + string(b"seed"))
    schema = record(0x03, struct.pack("<H", 1) + string(b"sensor_msgs/msg/Joy") + string(b"ros2msg") + u32(0))
    channel = record(0x04, struct.pack("<HH", 1, 1) + string(b"/t") + string(b"cdr") + u32(0))
    out += schema + channel + b"".join(records)
    return out + record(0x0F, u32(0)) + record(0x02, b"\0" * 20) + magic


def message(t):
    joy = cdr_header() + u32(0) + u32(1) + u32(1)
    return record(0x05, struct.pack("<HI", 1, 0) + u64(t) + u64(t) + joy)


def mcap_seeds(out):
    out.mkdir(parents=True, exist_ok=True)
    mib = 1 << 20
    # Declares 2 GiB, holds 1 MiB: refused on the declared size.
    (out / "zstd_declares_2gib.mcap").write_bytes(
        mcap([chunk(2 << 30, b"zstd", zstd_zeros(mib, 2 << 30))]))
    # 8 MiB of zeros in 256 bytes: within the fuzzer's limits.
    (out / "zstd_rle_8mib.mcap").write_bytes(
        mcap([chunk(8 * mib, b"zstd", zstd_zeros(8 * mib))]))
    # Five such chunks: 40 MiB, over the fuzzer's per-file limit (32 MiB).
    (out / "zstd_rle_5x8mib.mcap").write_bytes(
        mcap([chunk(8 * mib, b"zstd", zstd_zeros(8 * mib))] * 5))
    # A chunk that holds more than it declares.
    (out / "zstd_holds_more.mcap").write_bytes(
        mcap([chunk(mib, b"zstd", zstd_zeros(2 * mib, mib))]))
    # Messages stamped 0, 2^63 - 1 and 2^63 (beyond int64).
    (out / "message_times_extreme.mcap").write_bytes(
        mcap([message(0), message((1 << 63) - 1), message(1 << 63)]))


if __name__ == "__main__":
    root = pathlib.Path(sys.argv[1])
    cdr_seeds(root / "cdr_fuzzer")
    mcap_seeds(root / "mcap_fuzzer")
