"""The byte-level mutations of the fuzz suite (fuzzing.py) and the tables they draw from.

Every choice goes through the `random.Random` the caller passes, so a case's mutations replay
exactly from its key.
"""

from __future__ import annotations

import random

INTERESTING_NUMBERS = [
    "0",
    "-0",
    "1",
    "-1",
    "2",
    "7",
    "60",
    "255",
    "256",
    "65535",
    "65536",
    "2147483647",
    "2147483648",
    "-2147483649",
    "4294967295",
    "4294967296",
    "4294967332",
    "9223372036854775807",
    "9223372036854775808",
    "18446744073709551615",
    "18446744073709551616",
    "1e300",
    "-1e300",
    "1e38",
    "3.5e38",
    "1e-320",
    "1e99999",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "0x10",
    "1e",
    "--1",
    "+5",
    "0.5",
    "999999999999999999999999999999",
]
KEYWORDS = [
    ("ascii", "binary"),
    ("binary", "ascii"),
    ("binary", "binary_compressed"),
    ("binary_compressed", "binary"),
    ("binary_little_endian", "ascii"),
    ("ascii", "binary_little_endian"),
    ("binary_little_endian", "binary_big_endian"),
    ("float", "uchar"),
    ("float", "double"),
    ("uchar", "float"),
    ("int", "short"),
    ("float", "int"),
    ("uint", "uchar"),
    ("F", "U"),
    ("F", "I"),
    ("4", "8"),
    ("4", "2"),
    ("4", "1"),
    ("1", "4"),
    ("vertex", "face"),
    ("face", "vertex"),
    ("red", "green"),
    ("x", "y"),
    ("property", "element"),
    ("end_header", "comment"),
    ("DATA", "POINTS"),
    ("WIDTH", "HEIGHT"),
    ("revolute", "fixed"),
    ("revolute", "floating"),
    ("parent", "child"),
    ("link_1", "link_2"),
    ("link_5", "link_6"),
    ("tool0", "base_link"),
    ("true", "1"),
    ("[", "{"),
    ("]", "}"),
    (":", ": &a"),
    ("uchar", "uint"),
    ("num_cols", "num_rows"),
    ("obj_info", "comment"),
    ("COUNT 1", "COUNT 2"),
    ("SIZE 4", "SIZE 8"),
    ("f ", "v "),
    ("v ", "f "),
    ('"cloud"', '"name"'),
    ("0.", "1e300"),
    ("format", "comment"),
]
INSERTIONS = [
    b"\xde\xad\xbe\xef",
    b"\x00",
    b"\xff\xfe",
    b"\n",
    b"\r\n",
    b" ",
    b"#",
    b"nan ",
    b"1e300 ",
    b"obj_info num_cols 60\n",
    b"element face 9223372036854775807\n",
    b"comment \xde\xad\n",
    b"property float red\nproperty float green\nproperty uchar blue\n",
    b"property list uchar int vertex_indices\n",
    b"? [a, b]\n: 1\n",
    b"a: &a {b: *a}\n",
    b'<joint name="c" type="fixed"><parent link="link_2"/><child link="link_2"/></joint>',
    b'<link name="x"><link name="y"></link></link>',
    b"\xc3\x28",
    b'"\xff\xfe"',
    b"!!binary",
    b"&x ",
    b"*x ",
    b'"tags": ["a"],',
    b'"schema_version": 18446744073709551615,',
    b"[[[[[[[[[[",
    b"]]]]]]]]]]",
]


def _positions(data: bytes, token: bytes) -> list[int]:
    out, i = [], data.find(token)
    while i >= 0 and len(out) < 64:
        out.append(i)
        i = data.find(token, i + 1)
    return out


def mutate(data: bytes, rng: random.Random) -> bytes:
    """One random mutation of `data`."""
    n = len(data)
    op = rng.randrange(16)
    pos = rng.randrange(n + 1) if n else 0
    if op == 0 and n:  # bit flip
        b = bytearray(data)
        b[rng.randrange(n)] ^= 1 << rng.randrange(8)
        return bytes(b)
    if op == 1 and n:  # interesting byte
        b = bytearray(data)
        b[rng.randrange(n)] = rng.choice([0, 0xFF, 0x7F, 0x80, 0xDE, 0x0A, 0x20, 0x2D, 0x30, 0x39])
        return bytes(b)
    if op == 2:  # delete a range
        k = rng.choice([1, 1, 2, 4, 8, 64, n // 2 + 1])
        return data[:pos] + data[pos + k :]
    if op == 3:  # truncate
        return data[:pos]
    if op == 4 and n:  # duplicate a range
        a = rng.randrange(n)
        k = rng.choice([1, 4, 16, 256, 4096])
        return data[:pos] + data[a : a + k] + data[pos:]
    if op == 5:  # insert a known-troublesome snippet
        return data[:pos] + rng.choice(INSERTIONS) + data[pos:]
    if op == 6:  # replace a number with an interesting one
        import re

        nums = [m.span() for m in re.finditer(rb"-?\d+(\.\d+)?(e[-+]?\d+)?", data[:200000])]
        if nums:
            a, b = rng.choice(nums)
            return data[:a] + rng.choice(INTERESTING_NUMBERS).encode() + data[b:]
    if op == 7:  # swap a keyword
        old, new = rng.choice(KEYWORDS)
        where = _positions(data, old.encode())
        if where:
            a = rng.choice(where)
            return data[:a] + new.encode() + data[a + len(old) :]
    if op == 8:  # delete, duplicate or swap lines
        lines = data.split(b"\n")
        if len(lines) > 1:
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            how = rng.randrange(3)
            if how == 0:
                del lines[i]
            elif how == 1:
                lines.insert(i, lines[j])
            else:
                lines[i], lines[j] = lines[j], lines[i]
            return b"\n".join(lines)
    if op == 9:  # append garbage
        return data + rng.choice([b"\x00" * rng.choice([1, 8, 4096]), b"1 2 3\n", b"\xde\xad", b"extra\n", data[:64]])
    if op == 10:  # deep nesting
        depth = rng.choice([100, 1000, 100000])
        open_, close = rng.choice([(b"[", b"]"), (b'{"a":', b"}"), (b"<a>", b"</a>"), (b"- ", b"")])
        return data[:pos] + open_ * depth + close * depth + data[pos:]
    if op == 11:  # YAML alias bomb or cycle
        if rng.random() < 0.5:
            return b"a: &a {b: *a}\n" + data
        levels = rng.choice([3, 9])
        bomb = b"l0: &l0 [x, x, x, x, x, x, x, x, x]\n"
        for k in range(1, levels):
            refs = b", ".join([b"*l%d" % (k - 1)] * 9)
            bomb += b"l%d: &l%d [%s]\n" % (k, k, refs)
        return bomb + data
    if op == 12 and n:  # non-UTF-8 byte inside a string or token
        return data[:pos] + bytes([rng.choice([0x80, 0xC3, 0xDE, 0xFF, 0xED])]) + data[pos:]
    if op == 13:  # overwrite with random bytes
        k = rng.choice([1, 4, 16])
        return data[:pos] + bytes(rng.randrange(256) for _ in range(k)) + data[pos + k :]
    if op == 14:  # repeat the whole body
        return data + data[len(data) // 2 :]
    return data[:pos] + b" " + data[pos:]
