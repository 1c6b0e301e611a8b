#!/usr/bin/env python3
"""same_mesh.py INPUT.raw.txt DUMP.txt: exit 0 when the decoded dump is the input
mesh without its triangles that repeat a vertex: every decoded vertex is the input
vertex nearest to it (a one-to-one match, within half a quantisation step of 12
bits), and the decoded triangles are the remaining input triangles, each a cyclic
rotation of its input (orientation kept), as a multiset.  For small meshes only
(brute-force matching)."""
import sys


def load_raw(path):
    tok = open(path).read().split()
    i = tok.index('ncoord')
    n = int(tok[i + 1])
    ntri = int(tok[tok.index('ntri') + 1])
    c = tok.index('coords') + 1
    coords = [tuple(float(x) for x in tok[c + 3 * k:c + 3 * k + 3]) for k in range(n)]
    t = tok.index('triangles') + 1
    tris = [tuple(int(x) for x in tok[t + 3 * k:t + 3 * k + 3]) for k in range(ntri)]
    return coords, tris


def load_dump(path):
    lines = [l.split() for l in open(path) if not l.startswith('#')]
    i = next(k for k, l in enumerate(lines) if l[0] == 'positions')
    n = int(lines[i][1])
    coords = [tuple(float(x) for x in l[1:4]) for l in lines[i + 1:i + 1 + n]]
    j = next(k for k, l in enumerate(lines) if l[0] == 'triangles')
    tris = [tuple(int(x) for x in l[1:4]) for l in lines[j + 1:j + 1 + int(lines[j][1])]]
    return coords, tris


def canon(t):
    k = t.index(min(t))
    return t[k:] + t[:k]


def main():
    icoords, itris = load_raw(sys.argv[1])
    dcoords, dtris = load_dump(sys.argv[2])
    if len(icoords) != len(dcoords):
        sys.exit('vertex count %d != %d' % (len(dcoords), len(icoords)))
    span = max(max(c[d] for c in icoords) - min(c[d] for c in icoords) for d in range(3))
    tol = span / 4095 * 0.5 + 1e-6
    vmap = []
    for p in dcoords:
        dist = [max(abs(p[d] - q[d]) for d in range(3)) for q in icoords]
        best = min(range(len(icoords)), key=dist.__getitem__)
        if dist[best] > tol:
            sys.exit('decoded vertex %r matches no input vertex' % (p,))
        vmap.append(best)
    if len(set(vmap)) != len(vmap):
        sys.exit('decoded vertices do not match the input one to one')
    want = sorted(canon(t) for t in itris if len(set(t)) == 3)
    got = sorted(canon(tuple(vmap[v] for v in t)) for t in dtris)
    if want != got:
        sys.exit('decoded triangles differ from the input without degenerate ones')


main()
