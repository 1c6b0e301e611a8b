#!/usr/bin/env python3
"""The pack tests' reference: reads the source models (glTF 2.0, OBJ, ASCII PLY,
gzip-compressed or not) and the packed streams' dumps without assimp or any
w3dc code.  Pure Python 3.

  reference.py facts MODEL.glb|.gltf|.obj|.ply[.gz]
                                            what the summary must say (JSON):
                                            triangles, joints, clips, weight sums
  reference.py skin MODEL CLIP T [--moving] every vertex of the scene at time T of
                                            CLIP: skinned primitives by linear blend
                                            skinning (glTF 2.0 §3.7.3), the others
                                            placed by their node (node animation,
                                            §3.11), "x y z" a line; --moving: only
                                            the skins and the meshes below a node
                                            that CLIP animates
  reference.py track MODEL CLIP T0 T A0 AT  vertex by vertex: A0 and AT are one
                                            shape's vertices at T0 and T (w3dc pose,
                                            same order); each vertex of A0 is matched
                                            to the nearest source vertex at T0, and
                                            its place in AT compared with where the
                                            source moves that vertex at T.  Prints
                                            the largest miss, the largest motion
                                            from T0 to T, and the diagonal of A0
  reference.py sizes MODEL                  bytes of the source as published: the
                                            whole (glTF: with its buffers and images)
                                            and its images, "total images"
  reference.py dump2obj DUMP OUT.obj        the geometry of an .s3d dump (positions,
                                            normals, texture coordinates, triangles)
                                            as an OBJ, for Draco; prints the bytes of
                                            the stream without its Table 1 attribute
  reference.py distance A B                 two point files ("x y z" lines): the
                                            largest distance from a point of one to
                                            the nearest of the other, both ways, and
                                            the diagonal of A's bounding box
  reference.py near DUMP MODEL.obj|.ply[.gz] the decoded positions of an .s3d dump
                                            (w3dc decode) against the model's vertices:
                                            the largest distance both ways, per axis,
                                            in quantisation steps (pass: <= 0.5), and
                                            the float rounding allowed on top, in steps
"""
import base64
import gzip
import json
import math
import os
import struct
import sys

COMPONENTS = {5120: ('b', 1), 5121: ('B', 1), 5122: ('h', 2), 5123: ('H', 2),
              5125: ('I', 4), 5126: ('f', 4)}
WIDTH = {'SCALAR': 1, 'VEC2': 2, 'VEC3': 3, 'VEC4': 4, 'MAT4': 16}


def load(path):
    data = open(path, 'rb').read()
    buffers = []
    if data[:4] == b'glTF':
        jlen = struct.unpack_from('<I', data, 12)[0]
        doc = json.loads(data[20:20 + jlen])
        off = 20 + jlen
        if off + 8 <= len(data):
            blen = struct.unpack_from('<I', data, off)[0]
            buffers.append(data[off + 8:off + 8 + blen])
    else:
        doc = json.loads(data)
    folder = os.path.dirname(path)
    for i, b in enumerate(doc.get('buffers', [])):
        uri = b.get('uri')
        if uri is None:
            continue  # the GLB chunk, already loaded
        if uri.startswith('data:'):
            raw = base64.b64decode(uri.split(',', 1)[1])
        else:
            raw = open(os.path.join(folder, uri), 'rb').read()
        if i < len(buffers):
            buffers[i] = raw
        else:
            buffers.append(raw)
    return doc, buffers


def accessor(doc, buffers, index):
    a = doc['accessors'][index]
    fmt, size = COMPONENTS[a['componentType']]
    width = WIDTH[a['type']]
    n = a['count']
    if 'bufferView' not in a:
        return [[0.0] * width for _ in range(n)]
    bv = doc['bufferViews'][a['bufferView']]
    buf = buffers[bv.get('buffer', 0)]
    base = bv.get('byteOffset', 0) + a.get('byteOffset', 0)
    stride = bv.get('byteStride', size * width)
    out = []
    for i in range(n):
        row = list(struct.unpack_from('<%d%s' % (width, fmt), buf, base + i * stride))
        if a.get('normalized'):
            scale = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}[a['componentType']]
            row = [max(v / scale, -1.0) for v in row]
        out.append(row)
    return out


# Matrices: 4x4 row-major nested lists, column vectors.
def mat_mul(a, b):
    return [[sum(a[r][k] * b[k][c] for k in range(4)) for c in range(4)] for r in range(4)]


def mat_from_gltf(m):  # glTF stores column-major
    return [[m[4 * c + r] for c in range(4)] for r in range(4)]


def mat_trs(t, q, s):
    x, y, z, w = q
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return [[r[i][0] * s[0], r[i][1] * s[1], r[i][2] * s[2], t[i]] for i in range(3)] + \
        [[0.0, 0.0, 0.0, 1.0]]


def node_trs(node):
    return (node.get('translation', [0.0, 0.0, 0.0]), node.get('rotation', [0.0, 0.0, 0.0, 1.0]),
            node.get('scale', [1.0, 1.0, 1.0]))


def slerp(a, b, u):
    d = sum(x * y for x, y in zip(a, b))
    if d < 0:
        b, d = [-x for x in b], -d
    if d > 0.9995:
        q = [x + u * (y - x) for x, y in zip(a, b)]
    else:
        th = math.acos(min(1.0, d))
        sa, sb = math.sin((1 - u) * th), math.sin(u * th)
        q = [(sa * x + sb * y) / math.sin(th) for x, y in zip(a, b)]
    n = math.sqrt(sum(x * x for x in q))
    return [x / n for x in q]


def sample(doc, buffers, sampler, t):
    times = [r[0] for r in accessor(doc, buffers, sampler['input'])]
    values = accessor(doc, buffers, sampler['output'])
    if sampler.get('interpolation') == 'CUBICSPLINE':
        values = values[1::3]  # the key values between the tangents
    if t <= times[0]:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    k = max(i for i in range(len(times)) if times[i] <= t)
    if sampler.get('interpolation') == 'STEP':
        return values[k]
    u = (t - times[k]) / (times[k + 1] - times[k])
    if len(values[k]) == 4:
        return slerp(values[k], values[k + 1], u)
    return [x + u * (y - x) for x, y in zip(values[k], values[k + 1])]


def local_trs(doc, buffers, clip, t):
    """[translation, rotation, scale] of every node at time t of animation `clip` (None: rest)."""
    trs = [list(node_trs(n)) for n in doc['nodes']]
    if clip is not None:
        anim = doc['animations'][clip]
        for ch in anim['channels']:
            tgt = ch['target']
            if 'node' not in tgt or tgt['path'] not in ('translation', 'rotation', 'scale'):
                continue
            v = sample(doc, buffers, anim['samplers'][ch['sampler']], t)
            trs[tgt['node']][('translation', 'rotation', 'scale').index(tgt['path'])] = v
    return trs


def globals_at(doc, buffers, clip, t):
    """Global matrix of every node at time t of animation `clip` (None: rest)."""
    trs = local_trs(doc, buffers, clip, t)
    local = []
    for i, n in enumerate(doc['nodes']):
        local.append(mat_from_gltf(n['matrix']) if 'matrix' in n else mat_trs(*trs[i]))
    parent = {}
    for i, n in enumerate(doc['nodes']):
        for c in n.get('children', []):
            parent[c] = i
    out = [None] * len(doc['nodes'])

    def glob(i):
        if out[i] is None:
            out[i] = local[i] if i not in parent else mat_mul(glob(parent[i]), local[i])
        return out[i]
    for i in range(len(doc['nodes'])):
        glob(i)
    return out


def animated_below(doc, clip):
    """The nodes that animation `clip` moves: its targets and their descendants."""
    moved = set(ch['target']['node'] for ch in doc['animations'][clip]['channels']
                if 'node' in ch['target'])
    todo = list(moved)
    while todo:
        for c in doc['nodes'][todo.pop()].get('children', []):
            if c not in moved:
                moved.add(c)
                todo.append(c)
    return moved


def skinned(doc, buffers, clip, t, moving=False):
    g = globals_at(doc, buffers, clip, t)
    moved = animated_below(doc, clip) if moving else None
    pts = []
    for index, node in enumerate(doc['nodes']):
        if 'mesh' not in node:
            continue
        if 'skin' not in node:
            if moved is not None and index not in moved:
                continue
            # A rigid mesh: where its node puts it at time t.
            m = g[index]
            for prim in doc['meshes'][node['mesh']]['primitives']:
                for p in accessor(doc, buffers, prim['attributes']['POSITION']):
                    pts.append([m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3]
                                for r in range(3)])
            continue
        skin = doc['skins'][node['skin']]
        ibm = [mat_from_gltf(m) for m in accessor(doc, buffers, skin['inverseBindMatrices'])]
        joint_mats = [mat_mul(g[j], ibm[k]) for k, j in enumerate(skin['joints'])]
        for prim in doc['meshes'][node['mesh']]['primitives']:
            at = prim['attributes']
            pos = accessor(doc, buffers, at['POSITION'])
            joints = accessor(doc, buffers, at['JOINTS_0'])
            weights = accessor(doc, buffers, at['WEIGHTS_0'])
            for p, js, ws in zip(pos, joints, weights):
                total = sum(ws)
                v = [0.0, 0.0, 0.0]
                for j, w in zip(js, ws):
                    if w == 0:
                        continue
                    m = joint_mats[int(j)]
                    for r in range(3):
                        v[r] += w / total * (m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3])
                pts.append(v)
    return pts


def facts(doc, buffers):
    tris = 0
    renorm = 0
    for mesh in doc.get('meshes', []):
        for prim in mesh['primitives']:
            if prim.get('mode', 4) != 4:
                continue
            if 'indices' in prim:
                tris += doc['accessors'][prim['indices']]['count'] // 3
            else:
                tris += doc['accessors'][prim['attributes']['POSITION']]['count'] // 3
    # Weight sums are counted once per accessor (primitives may share one).
    seen = set()
    for mesh in doc.get('meshes', []):
        for prim in mesh['primitives']:
            w = prim['attributes'].get('WEIGHTS_0')
            if w is None or w in seen:
                continue
            seen.add(w)
            renorm += sum(1 for ws in accessor(doc, buffers, w) if abs(sum(ws) - 1) > 0.5 / 4095)
    return {'triangles': tris, 'joints': len(set(j for s in doc.get('skins', []) for j in s['joints'])),
            'clips': len(doc.get('animations', [])), 'weights_renormalised': renorm}


def obj_read(path):
    verts, tris = [], 0
    for line in open(path):
        f = line.split()
        if f and f[0] == 'v':
            verts.append([float(x) for x in f[1:4]])
        elif f and f[0] == 'f':
            tris += len(f) - 3
    return verts, tris


def ply_read(path):
    """The vertices (x, y, z) that faces use (the packed mesh drops the
    others: the dragon's res4 has 2) and the triangle count of an ASCII PLY
    (PLY's own header grammar: 'element NAME COUNT', 'property ...',
    'end_header')."""
    f = (gzip.open if path.lower().endswith('.gz') else open)(path, 'rt')
    if f.readline().strip() != 'ply' or f.readline().split()[:2] != ['format', 'ascii']:
        sys.exit(path + ': not an ASCII PLY')
    elements, props = [], {}
    for line in f:
        w = line.split()
        if w and w[0] == 'element':
            elements.append((w[1], int(w[2])))
            props[w[1]] = []
        elif w and w[0] == 'property':
            props[elements[-1][0]].append(w[-1])
        elif w and w[0] == 'end_header':
            break
    verts, used, tris = [], set(), 0
    for name, count in elements:
        for _ in range(count):
            w = f.readline().split()
            if name == 'vertex':
                at = [props['vertex'].index(a) for a in 'xyz']
                verts.append([float(w[k]) for k in at])
            elif name == 'face':
                tris += int(w[0]) - 2
                used.update(int(i) for i in w[1:1 + int(w[0])])
    return [verts[i] for i in sorted(used)], tris


def model_read(path):
    """Vertices and triangle count of an OBJ or PLY model."""
    return ply_read(path) if path.lower().endswith(('.ply', '.ply.gz')) else obj_read(path)


def dump_read(path):
    """coord_min/max, coord_qbits and the positions of a `w3dc decode` dump."""
    head, pos, lines = {}, [], open(path).read().split('\n')
    i = 0
    while i < len(lines):
        f = lines[i].split()
        if f and f[0] in ('coord_min', 'coord_max'):
            head[f[0]] = [float(x) for x in f[1:4]]
        elif f and f[0] == 'coord_qbits':
            head['qbits'] = int(f[1])
        elif f and f[0] == 'positions':
            n = int(f[1])
            pos = [[float(x) for x in lines[i + 1 + k].split()[1:4]] for k in range(n)]
            i += n
        i += 1
    return head, pos


def worst_step(a, b, step):
    """max over points p of a of min over q of b of max_axis |p - q| / step."""
    cell = max(step) * 4
    grid = {}
    for q in b:
        grid.setdefault(tuple(int(math.floor(c / cell)) for c in q), []).append(q)
    worst = 0.0
    for p in a:
        key = [int(math.floor(c / cell)) for c in p]
        best = float('inf')
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for q in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
                        best = min(best, max(abs(p[k] - q[k]) / step[k] for k in range(3)))
        worst = max(worst, best)
    return worst


def points_read(path):
    return [[float(x) for x in line.split()[:3]] for line in open(path) if line.strip()]


def nearest(a, b, cell):
    """For each point of a, the index of the nearest point of b."""
    grid = {}
    for j, q in enumerate(b):
        grid.setdefault(tuple(int(math.floor(c / cell)) for c in q), []).append(j)
    out = []
    for p in a:
        key = [int(math.floor(c / cell)) for c in p]
        best, at = float('inf'), -1
        for r in range(0, 64):
            # search shells of cells until a point is found, then one more
            for dx in range(-r, r + 1):
                for dy in range(-r, r + 1):
                    for dz in range(-r, r + 1):
                        if max(abs(dx), abs(dy), abs(dz)) != r:
                            continue
                        for j in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
                            d = math.dist(p, b[j])
                            if d < best:
                                best, at = d, j
            if best <= r * cell:
                break
        out.append(at)
    return out


def track(doc, buffers, clip, t0, t, a0, at):
    """(largest miss, largest motion, diagonal of a0): see the usage."""
    if len(a0) != len(at):
        sys.exit('track: %d and %d points' % (len(a0), len(at)))
    src0, src = skinned(doc, buffers, clip, t0), skinned(doc, buffers, clip, t)
    lo = [min(p[k] for p in a0) for k in range(3)]
    hi = [max(p[k] for p in a0) for k in range(3)]
    diag = math.dist(lo, hi)
    match = nearest(a0, src0, diag / 64)
    miss = max(math.dist(q, src[j]) for q, j in zip(at, match))
    motion = max(math.dist(p, q) for p, q in zip(a0, at))
    return miss, motion, diag


def worst_distance(a, b, cell):
    return max((math.dist(p, b[j]) for p, j in zip(a, nearest(a, b, cell))), default=0.0)


def sizes(path):
    """(all bytes of the model, bytes of its images)."""
    total = os.path.getsize(path)
    if not path.lower().endswith(('.glb', '.gltf')):
        return total, 0
    doc, _ = load(path)
    folder = os.path.dirname(path)
    images = 0
    for b in doc.get('buffers', []):
        uri = b.get('uri')
        if uri and not uri.startswith('data:'):
            total += os.path.getsize(os.path.join(folder, uri))
    for im in doc.get('images', []):
        if 'bufferView' in im:
            images += doc['bufferViews'][im['bufferView']]['byteLength']
        elif im.get('uri', '').startswith('data:'):
            images += len(base64.b64decode(im['uri'].split(',', 1)[1]))
        elif 'uri' in im:
            n = os.path.getsize(os.path.join(folder, im['uri']))
            images += n
            total += n
    return total, images


def dump2obj(dump, obj):
    """Writes the dump's geometry as an OBJ; returns the stream's bytes
    without the sections of its Table 1 (skin, sub-mesh) attributes."""
    lines = open(dump).read().split('\n')
    arrays, texcoord, sections, size, i = {}, None, {}, 0, 0
    while i < len(lines):
        f = lines[i].split()
        if not f:
            i += 1
            continue
        if f[0] == 'file_size':
            size = int(f[1])
        elif f[0] == 'floatattr' and len(f) > 7 and f[2] == 'n' and f[5] == '2' and f[7] == '4':
            texcoord = int(f[1])
        elif f[0] == 'section_bytes':
            sections = {f[k]: int(f[k + 1]) for k in range(1, len(f) - 1, 2)}
        elif f[0] in ('positions', 'normals', 'triangles', 'floatattr_data', 'intattr_data'):
            key = f[0] if f[0] in ('positions', 'normals', 'triangles') else f[0] + f[1]
            n = int(f[1] if f[0] in ('positions', 'normals', 'triangles') else f[2])
            arrays[key] = [lines[i + 1 + k].split()[1:] for k in range(n)]
            i += n
        i += 1
    uv = arrays.get('floatattr_data%d' % texcoord) if texcoord is not None else None
    with open(obj, 'w') as out:
        for p in arrays['positions']:
            out.write('v %s %s %s\n' % tuple(p))
        for n in arrays.get('normals', []):
            out.write('vn %s %s %s\n' % tuple(n))
        for t in uv or []:
            out.write('vt %s %s\n' % tuple(t))
        has_n = bool(arrays.get('normals'))
        for t in arrays['triangles']:
            c = [int(x) + 1 for x in t]
            if uv and has_n:
                out.write('f %d/%d/%d %d/%d/%d %d/%d/%d\n' % tuple(x for v in c for x in (v, v, v)))
            elif has_n:
                out.write('f %d//%d %d//%d %d//%d\n' % tuple(x for v in c for x in (v, v)))
            else:
                out.write('f %d %d %d\n' % tuple(c))
    table1 = sum(v for k, v in sections.items()
                 if (k.startswith('float') and k != 'float%s' % texcoord) or k.startswith('int'))
    return size - table1


def main():
    cmd, path = sys.argv[1], sys.argv[2]
    if cmd == 'dump2obj':
        print(dump2obj(path, sys.argv[3]))
        return
    if cmd == 'sizes':
        print('%d %d' % sizes(path))
        return
    if cmd == 'distance':
        a, b = points_read(path), points_read(sys.argv[3])
        lo = [min(p[k] for p in a) for k in range(3)]
        hi = [max(p[k] for p in a) for k in range(3)]
        diag = math.dist(lo, hi)
        cell = diag / 64
        print('%.9g %.9g' % (max(worst_distance(a, b, cell), worst_distance(b, a, cell)), diag))
        return
    if cmd == 'near':
        head, pos = dump_read(path)
        src, _ = model_read(sys.argv[3])
        levels = (1 << head['qbits']) - 1
        step = [(hi - lo) / levels for lo, hi in zip(head['coord_min'], head['coord_max'])]
        # The float32 rounding of the dequantisation (SC3DMC.md §8.2), in
        # steps: the step (relative 2^-24, times up to `levels`), the product
        # and the sum (each half an ulp of the result).
        big = max(abs(v) for v in head['coord_min'] + head['coord_max'])
        slack = max((3 * levels + big / st) * 2.0 ** -24 for st in step)
        print('%.6f %.6f' % (max(worst_step(pos, src, step), worst_step(src, pos, step)), slack))
        return
    if path.lower().endswith(('.obj', '.ply', '.ply.gz')):
        _, tris = model_read(path)
        print(json.dumps({'triangles': tris, 'joints': 0, 'clips': 0, 'weights_renormalised': 0}))
        return
    doc, buffers = load(path)
    if cmd == 'facts':
        print(json.dumps(facts(doc, buffers)))
    elif cmd == 'skin':
        clip = next(i for i, a in enumerate(doc.get('animations', []))
                    if a.get('name', 'clip%d' % i) == sys.argv[3] or 'clip%d' % i == sys.argv[3])
        for v in skinned(doc, buffers, clip, float(sys.argv[4]), '--moving' in sys.argv[5:]):
            print('%.7g %.7g %.7g' % tuple(v))
    elif cmd == 'track':
        clip = next(i for i, a in enumerate(doc.get('animations', []))
                    if a.get('name', 'clip%d' % i) == sys.argv[3] or 'clip%d' % i == sys.argv[3])
        print('%.9g %.9g %.9g' % track(doc, buffers, clip, float(sys.argv[4]), float(sys.argv[5]),
                                       points_read(sys.argv[6]), points_read(sys.argv[7])))
    else:
        sys.exit('unknown command ' + cmd)


if __name__ == '__main__':
    main()
