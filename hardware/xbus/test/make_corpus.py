#!/usr/bin/env python3
"""Writes the seed corpus of the Xbus fuzz target (fuzz/xbus_fuzz.cpp) into corpus/.

Each file is one control byte (chunk size 1 + b % 64; bit 7: payload bound 300 instead of 2048)
followed by bytes as they would come from the port: valid frames, the public MTData2 example
packets of Scottapotamas/xsens-mti (docs/mtmanager_packets.md, payloads only: header and checksum
added here), and broken ones (bad checksum, truncated, garbage, oversized, extended length).
Run: python3 hardware/xbus/test/make_corpus.py  (rewrites the files; deterministic).
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "corpus")


def frame(mid, payload=b"", bid=0xFF):
    if len(payload) > 254:
        head = bytes([bid, mid, 0xFF, len(payload) >> 8, len(payload) & 0xFF])
    else:
        head = bytes([bid, mid, len(payload)])
    body = head + payload
    return b"\xFA" + body + bytes([(-sum(body)) & 0xFF])


def hexbytes(text):
    return bytes(int(t, 16) for t in text.split())


# Scottapotamas/xsens-mti docs/mtmanager_packets.md, "Packet Example 6" and "Packet Breakdown".
GOLDEN_6 = hexbytes("10 20 02 46 82 10 60 04 01 C4 FC 3E 20 10 10 3F 71 CE 6C BE A5 6B CF 3C 61 3B D8 BD 69 1D 25 "
                    "E0 20 04 00 40 00 03")
GOLDEN_1 = hexbytes(
    "10 20 02 A6 55 10 60 04 00 57 47 2E 20 10 10 3F 7F 7D C4 BC 10 10 7D 3B A1 57 70 BD 7E C6 56 40 20 0C BD A2 1A "
    "F8 BE 2A 8E 96 41 1D 27 A2 40 10 0C B9 4F C8 00 B9 DA 24 00 3C C9 28 80 40 30 0C 3C 02 C8 9C 3C 35 F6 C8 3C DB "
    "0C 00 80 20 0C BB B1 7D 81 BB 96 32 00 3C 01 E8 41 80 30 10 3F 80 00 00 B6 E3 30 01 B6 C0 40 00 37 26 48 00 C0 "
    "20 0C BE 99 9C 24 3F B6 1B 56 3F 16 6A EB 30 10 04 00 01 86 DE E0 20 04 00 40 00 03")


def item(data_id, data):
    return struct.pack(">HB", data_id, len(data)) + data


def main():
    os.makedirs(OUT, exist_ok=True)
    g6 = frame(0x36, GOLDEN_6)
    g1 = frame(0x36, GOLDEN_1)
    fixed = (item(0x4021, struct.pack(">iii", int(-1.25 * 2**20), 0, int(9.75 * 2**20))) +
             item(0x8022, struct.pack(">IhIhIh", 0x80000000, 0, 0, -1, 0, 3)) +
             item(0x2013, struct.pack(">dddd", 1, 0, 0, 0)) + item(0x2014, struct.pack(">ffff", 0, 0.7071, 0.7071, 0)))
    bad = bytearray(g6)
    bad[-1] ^= 0x55
    files = {
        "go_to_config_ack": bytes([7]) + frame(0x31),
        "golden6_whole": bytes([63]) + g6,
        "golden6_bytewise": bytes([0]) + g6,
        "golden1": bytes([16]) + g1,
        "garbage_then_frames": bytes([5]) + b"\x00\xFA\x01\xFA\xFF" + g6 + b"\x13\x37" + g1,
        "bad_checksum_then_frame": bytes([9]) + bytes(bad) + g6,
        "truncated_then_frame": bytes([11]) + g6[:20] + g6,
        "extended_length": bytes([40]) + frame(0x36, item(0x1020, b"\x00\x01") + item(0x9990, bytes(255)) +
                                              item(0x9991, bytes(40))),
        "oversized_small_bound": bytes([0x80 | 20]) + frame(0x36, bytes(400)) + g6,
        "fixed_point_and_frames": bytes([3]) + frame(0x36, fixed),
        "corrupt_item_size": bytes([2]) + frame(0x36, item(0x2010, bytes(12))),
        "error_and_config": bytes([1]) + frame(0x42, b"\x21") + frame(0xC1, hexbytes("10 20 FF FF 20 10 00 64")) +
                            frame(0x01, hexbytes("06 30 00 01")),
    }
    for name, data in files.items():
        with open(os.path.join(OUT, name), "wb") as f:
            f.write(data)
    print(f"wrote {len(files)} files to {OUT}")


if __name__ == "__main__":
    main()
