#!/usr/bin/env bash
# tests/data/make_binary_fixtures.sh [DIR]: writes the binary and generated
# hostile fixtures (PLY files, garbage, a PNG posing as a scene, empty files,
# a 10000-deep element chain; JSON with a byte order mark, in UTF-16, with a
# NUL, a tab or bytes that are not UTF-8 inside a string, nested 100 deep)
# into DIR (default: this script's folder).
# The outputs are committed next to this script; tests/e2e_hostile.sh
# regenerates them into a temporary folder and fails if they differ, so the
# committed bytes and this script cannot drift apart. Deterministic: no
# randomness, no timestamps.
set -u
DIR=${1:-$(dirname "$0")}
mkdir -p "$DIR/a_directory.ply"
printf 'This folder stands in for a plyFile: ply_is_directory.xml points here.\n' \
    >"$DIR/a_directory.ply/README"
exec python3 - "$DIR" <<'PY'
import os, struct, sys, zlib
d = sys.argv[1]

def w(name, data):
    with open(os.path.join(d, name), 'wb') as f:
        f.write(data)

def header(comment, nv, nf, fmt='binary_little_endian', count='uchar', index='int'):
    # line 1 ply, 2 format, 3 comment, 4 element vertex, 5-7 x y z,
    # 8 element face, 9 property list, 10 end_header
    return ('ply\nformat %s 1.0\ncomment tessera hostile fixture: %s\n'
            'element vertex %s\nproperty float x\nproperty float y\nproperty float z\n'
            'element face %s\nproperty list %s %s vertex_indices\nend_header\n'
            % (fmt, comment, nv, nf, count, index)).encode()

V = [(-1, -1, -4), (1, -1, -4), (0, 1, -4), (0, 0, -3)]
F = [(0, 1, 2), (0, 1, 3), (1, 2, 3), (2, 0, 3)]

def verts(vs):
    return b''.join(struct.pack('<3f', *v) for v in vs)

def faces(fs):
    return b''.join(struct.pack('<B', len(f)) + struct.pack('<%di' % len(f), *f) for f in fs)

# a valid tetrahedron (used by the ok_* scenes and as a known-good reference)
w('ok_tetra.ply', header('a valid tetrahedron', 4, 4) + verts(V) + faces(F))
body = verts(V) + faces(F)
# cut inside face 1 (of 4): 48 vertex bytes, face 0 is 13 bytes, then 5 of face 1
w('ply_truncated.ply', header('cut inside face 1', 4, 4) + body[:48 + 13 + 5])
w('ply_wrong_vertex_count.ply', header('declares 8 vertices, holds 4', 8, 1) + verts(V) + faces(F[:1]))
w('ply_face_index_out_of_range.ply',
  header('face 1 uses index 4 of 4 vertices', 4, 2) + verts(V) + faces([(0, 1, 2), (1, 2, 4)]))
w('ply_face_negative_index.ply', header('face 0 uses index -1', 4, 1) + verts(V) + faces([(0, -1, 2)]))
w('ply_face_two_vertices.ply',
  header('face 2 has 2 vertices', 4, 3) + verts(V) + faces([(0, 1, 2), (0, 1, 3), (1, 2)]))
w('ply_unknown_format.ply', header('unknown format', 4, 4, fmt='binary_middle_endian') + body)
nan = [V[0], V[1], (0, float('nan'), -4), V[3]]
w('ply_nan_coordinate.ply', header('vertex 2 has a NaN y', 4, 4) + verts(nan) + faces(F))
w('ply_huge_count.ply', header('4000000000 vertices declared', 4000000000, 4) + body)
w('ply_huge_face_count.ply', header('4000000000 faces declared', 4, 4000000000) + body)
w('ply_float_list_count.ply', header('float list count', 4, 4, count='float') + body)
w('ply_not_ply.ply', b'hello, I am not a mesh\n')
w('ply_empty.ply', b'')
w('ply_no_end_header.ply', header('the header never ends', 4, 4)[:-len(b'end_header\n')])
asc = lambda c, nv, nf: header(c, nv, nf, fmt='ascii')
w('ply_ascii_nan.ply', asc('vertex 1 has nan', 4, 1) +
  b'-1 -1 -4\n1 nan -4\n0 1 -4\n0 0 -3\n3 0 1 2\n')
w('ply_ascii_short_face.ply', asc('face 0 says 3 indices, has 2', 4, 1) +
  b'-1 -1 -4\n1 -1 -4\n0 1 -4\n0 0 -3\n3 0 1\n')
w('ply_ascii_trailing_data.ply', asc('5 vertex lines, 4 declared', 4, 1) +
  b'-1 -1 -4\n1 -1 -4\n0 1 -4\n0 0 -3\n0 0 -2\n3 0 1 2\n')

# not XML at all
w('empty.xml', b'')
w('garbage_binary.xml', bytes((i * 167 + 13) % 256 for i in range(512)))
def png_chunk(t, data):
    return struct.pack('>I', len(data)) + t + data + struct.pack('>I', zlib.crc32(t + data))
png = (b'\x89PNG\r\n\x1a\n' + png_chunk(b'IHDR', struct.pack('>IIBBBBB', 2, 2, 8, 2, 0, 0, 0)) +
       png_chunk(b'IDAT', zlib.compress(b'\x00' + b'\xff\x00\x00' * 2 + b'\x00' + b'\x00\xff\x00' * 2, 9)) +
       png_chunk(b'IEND', b''))
w('png_as_scene.xml', png)
# 10000 nested elements inside <Scene>, all on line 2; no camera anywhere
w('deep_nesting.xml', b'<!-- hostile fixture: 10000-deep element chain -->\n<Scene>' +
  b'<N>' * 9999 + b'</N>' * 9999 + b'</Scene>\n')
# JSON scenes whose bytes matter (a byte order mark, raw control bytes, not
# UTF-8) or that are easier generated than typed; the error of each is on the
# line and column given in tests/data/hostile.tsv
w('json_empty.json', b'')
bom = b'\xef\xbb\xbf'
# the mark is not a character: the columns on line 1 are those without it
w('json_bom_missing_colon.json', bom + b'{"Scene" {}}\n')
w('json_bom_scene_empty.json', bom + b'{"Scene": {}}\n')
w('json_bom_gaze_true.json',
  bom + b'{"Scene": {"Cameras": {"Camera": {"_id": "1", "Gaze": true}}}}\n')
w('json_utf16le.json', '\ufeff{"Scene": {}}\n'.encode('utf-16-le'))
w('json_utf16be.json', '\ufeff{"Scene": {}}\n'.encode('utf-16-be'))
def in_string(raw):  # raw bytes inside the ImageName string, line 3, from column 23
    return (b'{"Scene": {\n  "Cameras": {"Camera": {"_id": "1",\n    "ImageName": "host' +
            raw + b'.png"}}\n}}\n')
w('json_nul_raw.json', in_string(b'\x00ile'))
w('json_control_char.json', in_string(b'\tile'))
w('json_invalid_utf8.json', in_string(b'\xff\xfeile'))
# 100 levels below "Scene" (the reader allows 64): objects, then arrays, on line 2
w('json_deep_objects_100.json',
  b'{"Scene": {\n  "Nest": ' + b'{"Nest": ' * 99 + b'null' + b'}' * 99 + b'\n}}\n')
w('json_deep_arrays_100.json', b'{"Scene": {\n  "Nest": ' + b'[' * 100 + b']' * 100 + b'\n}}\n')
PY
