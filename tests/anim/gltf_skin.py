#!/usr/bin/env python3
"""Independent glTF 2.0 skinning, for checking `w3dc pose` end to end.

  gltf_skin.py FILE.gltf T                  print the skinned positions at T s
  gltf_skin.py compare FILE.gltf T POSE TOL compare with a `w3dc pose` output

Evaluates the first animation at time T (LINEAR samplers: lerp, and slerp
for rotations; clamped at both ends; no looping), the node hierarchy, and
linear blend skinning of every primitive of every skinned mesh node with
the skin's inverseBindMatrices (glTF 2.0 §3.7.3: the skinned mesh node's own
transform is not applied).  Nothing here shares code with w3dc.

compare: the two point sets must match both ways: every POSE vertex has a
glTF vertex within TOL and every glTF vertex a POSE vertex (the orders
differ: w3dc prints the decoded SC3DMC order).  Prints the largest distance.
"""
import base64, json, math, os, struct, sys

COMP = {5120: 'b', 5121: 'B', 5122: 'h', 5123: 'H', 5125: 'I', 5126: 'f'}
NCOMP = {'SCALAR': 1, 'VEC2': 2, 'VEC3': 3, 'VEC4': 4, 'MAT4': 16}


def load(path):
    g = json.load(open(path))
    bufs = []
    for b in g['buffers']:
        uri = b['uri']
        if uri.startswith('data:'):
            bufs.append(base64.b64decode(uri.split(',', 1)[1]))
        else:
            bufs.append(open(os.path.join(os.path.dirname(path), uri), 'rb').read())
    return g, bufs


def accessor(g, bufs, i):
    a = g['accessors'][i]
    v = g['bufferViews'][a['bufferView']]
    n, fmt = NCOMP[a['type']], COMP[a['componentType']]
    size = struct.calcsize(fmt)
    stride = v.get('byteStride', n * size)
    base = v.get('byteOffset', 0) + a.get('byteOffset', 0)
    data = bufs[v['buffer']]
    out = []
    for k in range(a['count']):
        vals = struct.unpack_from('<%d%s' % (n, fmt), data, base + k * stride)
        if a.get('normalized') and fmt != 'f':
            vals = tuple(x / float((1 << (8 * size)) - 1) for x in vals)
        out.append(vals)
    return out


def slerp(a, b, u):
    d = sum(x * y for x, y in zip(a, b))
    s = 1.0
    if d < 0:
        s, d = -1.0, -d
    if d > 1 - 1e-12:
        wa, wb = 1 - u, u
    else:
        th = math.acos(d)
        wa, wb = math.sin((1 - u) * th) / math.sin(th), math.sin(u * th) / math.sin(th)
    q = [wa * x + s * wb * y for x, y in zip(a, b)]
    n = math.sqrt(sum(x * x for x in q))
    return [x / n for x in q]


def node_trs(g, bufs, t):
    trs = []
    for n in g['nodes']:
        trs.append({'translation': list(n.get('translation', [0, 0, 0])),
                    'rotation': list(n.get('rotation', [0, 0, 0, 1])),
                    'scale': list(n.get('scale', [1, 1, 1]))})
    anims = g.get('animations', [])
    if not anims:
        return trs
    an = anims[0]
    for ch in an['channels']:
        s = an['samplers'][ch['sampler']]
        path = ch['target']['path']
        if path not in ('translation', 'rotation', 'scale'):
            continue
        times = [x[0] for x in accessor(g, bufs, s['input'])]
        vals = accessor(g, bufs, s['output'])
        k = 0
        while k + 1 < len(times) and times[k + 1] <= t:
            k += 1
        u = 0.0
        if k + 1 < len(times) and t > times[k]:
            u = (t - times[k]) / (times[k + 1] - times[k])
        a, b = vals[k], vals[min(k + 1, len(times) - 1)]
        if path == 'rotation':
            v = slerp(a, b, u)
        else:
            v = [x + u * (y - x) for x, y in zip(a, b)]
        trs[ch['target']['node']][path] = v
    return trs


def mat_of_trs(p):
    x, y, z, w = p['rotation']
    sx, sy, sz = p['scale']
    tx, ty, tz = p['translation']
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return [[r[0][0] * sx, r[0][1] * sy, r[0][2] * sz, tx],
            [r[1][0] * sx, r[1][1] * sy, r[1][2] * sz, ty],
            [r[2][0] * sx, r[2][1] * sy, r[2][2] * sz, tz],
            [0, 0, 0, 1]]


def mat_of_cols(m):  # glTF column-major 16 -> rows
    return [[m[4 * c + r] for c in range(4)] for r in range(4)]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def skinned_positions(path, t):
    g, bufs = load(path)
    trs = node_trs(g, bufs, t)
    local = [mat_of_cols(n['matrix']) if 'matrix' in n else mat_of_trs(trs[i])
             for i, n in enumerate(g['nodes'])]
    world = [None] * len(g['nodes'])

    def visit(i, parent):
        world[i] = mul(parent, local[i])
        for c in g['nodes'][i].get('children', []):
            visit(c, world[i])
    ident = [[1 if r == c else 0 for c in range(4)] for r in range(4)]
    for root in g['scenes'][g.get('scene', 0)]['nodes']:
        visit(root, ident)
    out = []
    for i, n in enumerate(g['nodes']):
        if 'mesh' not in n or 'skin' not in n:
            continue
        skin = g['skins'][n['skin']]
        ibm = [mat_of_cols(m) for m in accessor(g, bufs, skin['inverseBindMatrices'])]
        joint = [mul(world[j], ibm[k]) for k, j in enumerate(skin['joints'])]
        for prim in g['meshes'][n['mesh']]['primitives']:
            at = prim['attributes']
            pos = accessor(g, bufs, at['POSITION'])
            js = accessor(g, bufs, at['JOINTS_0'])
            ws = accessor(g, bufs, at['WEIGHTS_0'])
            for p, jv, wv in zip(pos, js, ws):
                total = sum(wv)
                q = [0.0, 0.0, 0.0]
                for j, w in zip(jv, wv):
                    if w == 0:
                        continue
                    m = joint[j]
                    for r in range(3):
                        q[r] += w / total * (m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3])
                out.append(q)
    return out


def nearest_all(a, b, cell):
    """For each point of a, the distance to the nearest point of b."""
    grid = {}
    for p in b:
        grid.setdefault(tuple(int(math.floor(x / cell)) for x in p), []).append(p)
    res = []
    for p in a:
        c = [int(math.floor(x / cell)) for x in p]
        best = float('inf')
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for q in grid.get((c[0] + dx, c[1] + dy, c[2] + dz), ()):
                        best = min(best, math.dist(p, q))
        res.append(best)
    return res


def main():
    if sys.argv[1] == 'compare':
        ref = skinned_positions(sys.argv[2], float(sys.argv[3]))
        ours = [list(map(float, line.split())) for line in open(sys.argv[4]) if line.strip()]
        tol = float(sys.argv[5])
        d1 = nearest_all(ours, ref, tol)
        d2 = nearest_all(ref, ours, tol)
        worst = max(d1 + d2)
        print('vertices %d (glTF %d), largest distance %.3g (tolerance %g)'
              % (len(ours), len(ref), worst, tol))
        sys.exit(0 if worst <= tol else 1)
    for p in skinned_positions(sys.argv[1], float(sys.argv[2])):
        print('%.9g %.9g %.9g' % tuple(p))


if __name__ == '__main__':
    main()
