"""Independent decode of a PCD binary_compressed file with x y z as the first three F4 fields
(both clouds here): a plain LZF decoder and array reads of the field blocks, sharing no code
with the crate. Prints the finite and non-finite counts, the coordinate sums and the first and
last finite points that tests/io.rs checks against.

    python3 reference_decode.py anymal_stairs_06.pcd
"""
import array
import math
import struct
import sys


def lzf(inp, n):
    out = bytearray()
    ip = 0
    while ip < len(inp):
        c = inp[ip]
        ip += 1
        if c < 32:
            out += inp[ip:ip + c + 1]
            ip += c + 1
        else:
            length = c >> 5
            if length == 7:
                length += inp[ip]
                ip += 1
            ref = len(out) - ((c & 31) << 8) - 1 - inp[ip]
            ip += 1
            for k in range(length + 2):
                out.append(out[ref + k])
    assert len(out) == n
    return bytes(out)


d = open(sys.argv[1], 'rb').read()
i = d.index(b'DATA binary_compressed\n') + len('DATA binary_compressed\n')
header = d[:i].decode()
assert 'FIELDS x y z' in header and 'SIZE 4 4 4' in header and 'TYPE F F F' in header
pts = int([l for l in header.splitlines() if l.startswith('POINTS')][0].split()[1])
c, u = struct.unpack('<II', d[i:i + 8])
raw = lzf(d[i + 8:i + 8 + c], u)
x, y, z = (array.array('f', raw[4 * pts * k:4 * pts * (k + 1)]) for k in range(3))
fin = [p for p in zip(x, y, z) if all(math.isfinite(v) for v in p)]
print(len(fin), pts - len(fin), [sum(p[k] for p in fin) for k in range(3)], fin[0], fin[-1])
