#!/usr/bin/env python3
# Usage: scripts/free_component_gap.py REST.obj FINAL.obj... (README "Definitions", free
# components). Ball-to-hand gap: min over ball vertices of the point-to-triangle distance to the armadillo
# (the other component), for the rest mesh and a replayed final mesh; prints both and the change
# as a fraction of the rest bounding-box diagonal.
import sys, math
def read_obj(p):
    V, F = [], []
    for line in open(p):
        t = line.split()
        if not t: continue
        if t[0] == 'v': V.append(tuple(map(float, t[1:4])))
        elif t[0] == 'f': F.append(tuple(int(x.split('/')[0]) - 1 for x in t[1:4]))
    return V, F
def sub(a,b): return (a[0]-b[0],a[1]-b[1],a[2]-b[2])
def dot(a,b): return a[0]*b[0]+a[1]*b[1]+a[2]*b[2]
def closest(p,a,b,c):  # Ericson, Real-Time Collision Detection 5.1.5
    ab,ac,ap=sub(b,a),sub(c,a),sub(p,a); d1,d2=dot(ab,ap),dot(ac,ap)
    if d1<=0 and d2<=0: return a
    bp=sub(p,b); d3,d4=dot(ab,bp),dot(ac,bp)
    if d3>=0 and d4<=d3: return b
    vc=d1*d4-d3*d2
    if vc<=0 and d1>=0 and d3<=0: v=d1/(d1-d3); return (a[0]+v*ab[0],a[1]+v*ab[1],a[2]+v*ab[2])
    cp=sub(p,c); d5,d6=dot(ab,cp),dot(ac,cp)
    if d6>=0 and d5<=d6: return c
    vb=d5*d2-d1*d6
    if vb<=0 and d2>=0 and d6<=0: w=d2/(d2-d6); return (a[0]+w*ac[0],a[1]+w*ac[1],a[2]+w*ac[2])
    va=d3*d6-d5*d4
    if va<=0 and d4-d3>=0 and d5-d6>=0:
        w=(d4-d3)/((d4-d3)+(d5-d6)); return (b[0]+w*(c[0]-b[0]),b[1]+w*(c[1]-b[1]),b[2]+w*(c[2]-b[2]))
    den=1/(va+vb+vc); v=vb*den; w=vc*den
    return (a[0]+ab[0]*v+ac[0]*w,a[1]+ab[1]*v+ac[1]*w,a[2]+ab[2]*v+ac[2]*w)
def components(n,F):
    p=list(range(n))
    def find(x):
        while p[x]!=x: p[x]=p[p[x]]; x=p[x]
        return x
    for f in F:
        for k in (1,2): p[find(f[0])]=find(f[k])
    return [find(v) for v in range(n)]
def gap(V,F,lab,ball):
    ballv=[v for v in range(len(V)) if lab[v]==ball]
    bmin=[min(V[v][k] for v in ballv) for k in range(3)]; bmax=[max(V[v][k] for v in ballv) for k in range(3)]
    # Only the other component's faces with a corner within R of the ball's box.
    near=[f for f in F if lab[f[0]]!=ball and any(all(bmin[k]-R<=V[i][k]<=bmax[k]+R for k in range(3)) for i in f)]
    best=math.inf
    for v in ballv:
        for f in near:
            best=min(best,math.dist(V[v],closest(V[v],V[f[0]],V[f[1]],V[f[2]])))
    return best
rest=sys.argv[1]; V0,F0=read_obj(rest)
lab=components(len(V0),F0)
sizes={}
for l in lab: sizes[l]=sizes.get(l,0)+1
ball=min(sizes,key=sizes.get)
diag=math.dist([min(v[k] for v in V0) for k in range(3)],[max(v[k] for v in V0) for k in range(3)])
R=0.05*diag
g0=gap(V0,F0,lab,ball)
print(f"ball: {sizes[ball]} vertices; diagonal {diag:.6g}; rest gap {g0:.6g}")
for p in sys.argv[2:]:
    V,_=read_obj(p)
    g=gap(V,F0,lab,ball)
    print(f"{p}: gap {g:.6g}, change {g-g0:+.6g} = {100*(g-g0)/diag:+.4f}% of the diagonal")
