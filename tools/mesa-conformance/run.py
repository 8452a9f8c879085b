#!/usr/bin/env python3
"""Mesa conformance test for `raylit shade`.

Generates seeded random and hard lighting cases, evaluates each with Mesa's
fixed-function pipeline (OSMesa, GL_FEEDBACK), with a float64 evaluation of `docs/lighting.md`,
and with `raylit shade`, and compares them per channel with `docs/lighting.md`'s tolerance
1e-5 * max(1, |value|) * max(1, n / 32).

  python3 tools/mesa-conformance/run.py --raylit target/release/raylit
  python3 tools/mesa-conformance/run.py --self-check     # Mesa vs float64 only

Exit status: 0 all within tolerance; 1 failures; 2 bad usage or raylit missing/crashing;
3 skipped because Mesa/PyOpenGL cannot be loaded ("skipped: ..." on stdout) -- only
with --strict-skip; without it a skip exits 0.
"""

import argparse
import json
import math
import os
import random
import shutil
import struct
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import mesa_shade  # noqa: E402
from mesa_shade import FIELDS, reference_shade, resolve_material, cos_cutoff  # noqa: E402

# The repository's release build, from the repository root two folders up.
DEFAULT_RAYLIT = os.path.join(HERE, "..", "..", "target", "release", "raylit")

# Tags of hard cases where Mesa is known to depart from `docs/lighting.md` (README.md, "Where
# Mesa departs from the specification"). For them the reference for raylit is the
# float64 `docs/lighting.md` evaluation, and Mesa's value is shown for information.
DEPARTURES = {
    "spot_edge": "spot exactly on the cone's edge: Mesa tests t > cos(cutoff), "
                 "`docs/lighting.md` t >= cos(cutoff)",
    "d0_attenuated": "point/spot light exactly at P with attenuation != [1,0,0]: Mesa NaN",
    "shininess0_mixed": "two-sided, this side's shininess 0, the other side's not, "
                        "N.L > 0 >= N.H: Mesa computes 0^0 = 0",
    "shininess0_attenuated": "shininess 0 (both sides when two-sided) and a light "
                             "with attenuation != [1,0,0] or a spot cutoff != 180, "
                             "N.L > 0: Mesa's specular factor is (N.L)^(N.L), not 1",
}


def f32(x):
    return struct.unpack("f", struct.pack("f", float(x)))[0]


def f32v(v):
    return [f32(x) for x in v]


# ---------------------------------------------------------------------------
# geometry helpers (float64, on the f32-rounded inputs)
# ---------------------------------------------------------------------------

def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def length(a):
    return math.sqrt(dot(a, a))


def unit(a):
    n = length(a)
    return [a[0] / n, a[1] / n, a[2] / n]


def rand_dir(rng):
    while True:
        v = [rng.uniform(-1, 1) for _ in range(3)]
        n = length(v)
        if 0.2 < n <= 1.0:
            return [x / n for x in v]


def light_geometry(light, P):
    """(L, d) for a light at P; d None for directional; L None when d == 0."""
    if light["type"] == "directional":
        return unit([-x for x in light["direction"]]), None
    D = sub(light["position"], P)
    d = length(D)
    if d == 0.0:
        return None, 0.0
    return [x / d for x in D], d


def case_tags(model, lights, material, q):
    """Which known-departure tags apply to a case (computed, not declared)."""
    tags = set()
    back = bool(q.get("back")) and model["two_sided"]
    side = resolve_material(material, back)
    other = resolve_material(material, not back)
    P = q["position"]
    N = unit(q["normal"])
    if back:
        N = [-x for x in N]
    V = unit([-x for x in P]) if model["local_viewer"] else [0.0, 0.0, 1.0]
    for li in lights:
        L, d = light_geometry(li, P)
        if d == 0.0:
            if list(li.get("attenuation", [1, 0, 0])) != [1.0, 0.0, 0.0]:
                tags.add("d0_attenuated")
            continue
        if li["type"] == "spot" and li["cutoff"] != 180.0:
            t = -dot(L, unit(li["direction"]))
            if t == cos_cutoff(li["cutoff"]):
                tags.add("spot_edge")
        if side["shininess"] != 0.0 or dot(N, L) <= 0.0:
            continue
        # Mesa's shortcut for "shininess is zero": the front's, and the back's too
        # when two-sided (ffvertex_prog.c, material_shininess_is_zero)
        shortcut = (resolve_material(material, False)["shininess"] == 0.0 and
                    (not model["two_sided"] or
                     resolve_material(material, True)["shininess"] == 0.0))
        if shortcut:
            attenuated = li["type"] != "directional" and (
                list(li["attenuation"]) != [1.0, 0.0, 0.0] or
                (li["type"] == "spot" and li["cutoff"] != 180.0))
            if attenuated:
                tags.add("shininess0_attenuated")
        elif model["two_sided"] and other["shininess"] != 0.0:
            H = [L[k] + V[k] for k in range(3)]
            if dot(N, H) <= 0.0:
                tags.add("shininess0_mixed")
    return tags


def case_ok(model, lights, material, q):
    """Rejects random cases near a discontinuity or an ill-conditioned spot, where one
    ulp of float32 changes the answer by more than the tolerance."""
    back = bool(q.get("back")) and model["two_sided"]
    side = resolve_material(material, back)
    P = q["position"]
    if length(q["normal"]) < 1e-3:
        return False
    N = unit(q["normal"])
    if back:
        N = [-x for x in N]
    if model["local_viewer"] and length(P) < 0.5:
        return False
    V = unit([-x for x in P]) if model["local_viewer"] else [0.0, 0.0, 1.0]
    n = side["shininess"]
    for li in lights:
        L, d = light_geometry(li, P)
        if d is not None and d < 0.3:
            return False
        nl = dot(N, L)
        if abs(nl) < 1e-3:                      # the f = [N.L > 0] step
            return False
        if li["type"] == "spot" and li["cutoff"] != 180.0:
            t = -dot(L, unit(li["direction"]))
            if abs(t - cos_cutoff(li["cutoff"])) < 1e-4:   # the cone's edge
                return False
            if t > 0 and li["exponent"] > 0 and t < 1e-3:
                return False
        if nl > 0:
            H = [L[k] + V[k] for k in range(3)]
            if length(H) < 0.05:                # H = normalize(L + V) ill-conditioned
                return False
            nh = dot(N, unit(H))
            if n > 0 and abs(nh) < 1e-3:        # x^n with tiny n is steep near x = 0
                return False
    return True


# ---------------------------------------------------------------------------
# case generation
# ---------------------------------------------------------------------------

def rcolor(rng, lo, hi):
    return [rng.uniform(lo, hi) for _ in range(3)]


def rand_light(rng, kind=None):
    kind = kind or rng.choice(["directional", "point", "spot"])
    li = {"type": kind,
          "ambient": rcolor(rng, 0.0, 0.2) if rng.random() < 0.7 else [0.0, 0.0, 0.0],
          "diffuse": rcolor(rng, 0.0, 1.0),
          "specular": rcolor(rng, 0.0, 1.0) if rng.random() < 0.9 else [0.0, 0.0, 0.0]}
    if kind == "directional":
        li["direction"] = [x * rng.uniform(0.3, 3.0) for x in rand_dir(rng)]
        return li
    li["position"] = [rng.uniform(-6, 6), rng.uniform(-6, 6), rng.uniform(-10, 3)]
    r = rng.random()
    if r < 0.3:
        li["attenuation"] = [1.0, 0.0, 0.0]
    elif r < 0.4:
        li["attenuation"] = [0.0, rng.uniform(0.05, 0.5), rng.uniform(0.0, 0.1)]
    elif r < 0.45:
        li["attenuation"] = [0.0, 0.0, rng.uniform(0.01, 0.2)]
    else:
        li["attenuation"] = [rng.uniform(0.3, 2.0), rng.uniform(0.0, 0.3),
                             rng.uniform(0.0, 0.05)]
    if kind == "spot":
        target = [rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-8, -2)]
        axis = unit(sub(target, li["position"]))
        axis = unit([axis[k] + 0.3 * rng.uniform(-1, 1) for k in range(3)])
        li["direction"] = [x * rng.uniform(0.5, 2.0) for x in axis]
        r = rng.random()
        li["cutoff"] = (180.0 if r < 0.1 else 90.0 if r < 0.2 else
                        float(rng.randint(1, 89)) if r < 0.4 else rng.uniform(5.0, 90.0))
        r = rng.random()
        li["exponent"] = (0.0 if r < 0.25 else rng.uniform(0, 10) if r < 0.75 else
                          128.0 if r < 0.8 else rng.uniform(0, 128))
    return li


def rand_shininess(rng):
    r = rng.random()
    if r < 0.1:
        return 0.0
    if r < 0.15:
        return 128.0
    if r < 0.35:
        return float(rng.randint(1, 128))
    if r < 0.45:
        return rng.uniform(0.0, 2.0)
    return rng.uniform(0.0, 128.0)


def rand_material(rng, name, with_back):
    m = {"name": name,
         "ambient": rcolor(rng, 0.0, 1.0),
         "diffuse": rcolor(rng, 0.0, 1.0) + [1.0 if rng.random() < 0.5 else rng.random()],
         "specular": rcolor(rng, 0.0, 1.0) if rng.random() < 0.9 else [0.0, 0.0, 0.0],
         "emission": rcolor(rng, 0.0, 0.2) if rng.random() < 0.5 else [0.0, 0.0, 0.0],
         "shininess": rand_shininess(rng)}
    if with_back:
        back = {}
        for key in ("ambient", "diffuse", "specular", "emission", "shininess"):
            if rng.random() < 0.6:
                if key == "shininess":
                    back[key] = rand_shininess(rng)
                elif key == "diffuse":
                    back[key] = rcolor(rng, 0.0, 1.0) + [rng.random()]
                else:
                    back[key] = rcolor(rng, 0.0, 1.0 if key != "emission" else 0.2)
        if back:
            m["back"] = back
    return m


def rand_query(rng, lights, materials):
    if rng.random() < 0.08:   # behind the eye (z > 0)
        P = [rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(0.5, 4)]
    else:
        P = [rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-9, -1)]
    r = rng.random()
    if r < 0.4:
        # towards a light, jittered, so that diffuse and specular terms are not rare
        li = rng.choice(lights)
        L, _ = light_geometry(li, P)
        if L is None:
            L = rand_dir(rng)
        N = unit([L[k] + rng.uniform(-0.8, 0.8) for k in range(3)])
    elif r < 0.6:
        # halfway between a light and the viewer: strong highlights
        li = rng.choice(lights)
        L, _ = light_geometry(li, P)
        V = unit([-x for x in P])
        N = unit([L[k] + V[k] + rng.uniform(-0.2, 0.2) for k in range(3)])
    else:
        N = rand_dir(rng)
    N = [x * (10 ** rng.uniform(-1.5, 1.5)) for x in N]     # not unit length
    return {"position": P, "normal": N, "material": rng.choice(materials)["name"],
            "back": rng.random() < 0.4}


def round_group(g):
    """All inputs exactly representable in float32: Mesa, raylit and the f64
    evaluator then see the very same numbers."""
    m = g["model"]
    m["ambient"] = f32v(m["ambient"])
    for li in g["lights"]:
        for k in ("position", "direction", "ambient", "diffuse", "specular",
                  "attenuation"):
            if k in li:
                li[k] = f32v(li[k])
        for k in ("cutoff", "exponent"):
            if k in li:
                li[k] = f32(li[k])
    for mat in g["materials"]:
        for side in (mat, mat.get("back", {})):
            for k in ("ambient", "diffuse", "specular", "emission"):
                if k in side:
                    side[k] = f32v(side[k])
            if "shininess" in side:
                side["shininess"] = f32(side["shininess"])
    for q in g["queries"]:
        q["position"] = f32v(q["position"])
        q["normal"] = f32v(q["normal"])


def evaluate_group(g):
    by_name = {m["name"]: m for m in g["materials"]}
    return [reference_shade(g["model"], g["lights"], by_name[q["material"]], q)
            for q in g["queries"]]


def scale_group(g, limit=0.9):
    """Scales every light colour, the global ambient and the emissions so that no
    unclamped channel of any query's colour reaches `limit` (< 1): OpenGL clamps
    fixed-function colours to [0, 1]. The colour is linear in all of them."""
    for _ in range(4):
        refs = evaluate_group(g)
        top = max([max(r["color"][:3]) for r in refs] + [0.0])
        if top < limit:
            return
        s = 0.95 * limit / top
        m = g["model"]
        m["ambient"] = [x * s for x in m["ambient"][:3]] + m["ambient"][3:]
        for li in g["lights"]:
            for k in ("ambient", "diffuse", "specular"):
                li[k] = [x * s for x in li[k]]
        for mat in g["materials"]:
            for side in (mat, mat.get("back", {})):
                if "emission" in side:
                    side["emission"] = [x * s for x in side["emission"]]
        round_group(g)
    raise RuntimeError("could not scale a group below 1")


def random_group(rng, nq):
    model = {"ambient": rcolor(rng, 0.0, 0.3) + [1.0],
             "local_viewer": rng.random() < 0.5,
             "two_sided": rng.random() < 0.5,
             "separate_specular": rng.random() < 0.3}
    nl = rng.randint(1, 8)
    lights = [rand_light(rng) for _ in range(nl)]
    nm = rng.randint(1, 3)
    materials = [rand_material(rng, "m%d" % i,
                               rng.random() < (0.7 if model["two_sided"] else 0.3))
                 for i in range(nm)]
    g = {"name": None, "model": model, "lights": lights, "materials": materials,
         "queries": [], "tags": []}
    round_group(g)
    by_name = {m["name"]: m for m in materials}
    tries = 0
    while len(g["queries"]) < nq and tries < nq * 200:
        tries += 1
        q = rand_query(rng, lights, materials)
        q["position"], q["normal"] = f32v(q["position"]), f32v(q["normal"])
        if case_ok(model, lights, by_name[q["material"]], q):
            g["queries"].append(q)
            g["tags"].append("random")
    return g


def hard_groups(rng):
    """Hand-made cases at the edges `docs/lighting.md` fixes. Numbers are chosen so that the
    critical quantity (N.L, t, d) is exact in float32 as well as in float64."""
    groups = []

    def G(name, model, lights, materials, queries, tags):
        base = {"ambient": [0.05, 0.05, 0.05, 1.0], "local_viewer": True,
                "two_sided": False, "separate_specular": False}
        base.update(model)
        g = {"name": name, "model": base, "lights": lights, "materials": materials,
             "queries": queries, "tags": tags}
        round_group(g)
        groups.append(g)

    W = lambda s: [s, s, s]  # noqa: E731
    mat = lambda name, n, **kw: dict({"name": name, "ambient": [0.3, 0.25, 0.2],  # noqa
                                      "diffuse": [0.4, 0.5, 0.3, 0.8],
                                      "specular": [0.5, 0.4, 0.6],
                                      "emission": [0.01, 0.02, 0.0], "shininess": n},
                                     **kw)
    shin = [0.0, 0.5, 1.0, 10.0, 64.0, 128.0]
    mats = [mat("n%d" % i, n) for i, n in enumerate(shin)]

    # N.L = 0 exactly: L = (1,0,0) exactly, N = (0, 2.5, 0) or (0, 0, 3)
    for lv in (True, False):
        lights = [{"type": "directional", "direction": [-2.0, 0.0, 0.0],
                   "ambient": W(0.1), "diffuse": W(0.5), "specular": W(0.5)},
                  {"type": "point", "position": [3.0, 1.0, -4.0],
                   "attenuation": [1.0, 0.0, 0.0],
                   "ambient": W(0.1), "diffuse": W(0.3), "specular": W(0.4)}]
        qs = []
        for m in mats:
            for N in ([0.0, 2.5, 0.0], [0.0, 0.0, 3.0], [0.0, -0.5, 0.0]):
                qs.append({"position": [0.0, 1.0, -4.0], "normal": N,
                           "material": m["name"], "back": False})
        G("nl_zero_lv%d" % lv, {"local_viewer": lv}, lights, mats, qs,
          ["nl_zero"] * len(qs))

    # grazing: N.L = +-1e-3, 1e-2 (exact-ish and far from the step in f32)
    lights = [{"type": "directional", "direction": [0.0, -1.0, 0.0],
               "ambient": W(0.05), "diffuse": W(0.6), "specular": W(0.6)}]
    qs = []
    for m in mats:
        for c in (1e-2, 2e-3, -2e-3, -1e-2):
            N = [math.sqrt(1 - c * c), c, 0.0]
            qs.append({"position": [1.0, -1.0, -5.0], "normal": N,
                       "material": m["name"], "back": False})
    G("grazing", {"local_viewer": False}, lights, mats, qs, ["grazing"] * len(qs))

    # shininess 0: 0^0 = 1 -- N.L > 0 with N.H < 0, = 0 (impossible exactly), > 0
    lights = [{"type": "directional", "direction": [-0.6, 0.0, 0.8],
               "ambient": W(0.05), "diffuse": W(0.3), "specular": W(0.5)}]
    m0 = [mat("s0", 0.0), mat("s0b", 0.0, back={"shininess": 0.0}),
          mat("s0b5", 0.0, back={"shininess": 5.0}),
          mat("s5b0", 5.0, back={"shininess": 0.0})]
    for two in (False, True):
        qs = []
        for m in m0:
            for N, back in (([0.0, 0.0, -1.0], False), ([0.6, 0.0, -0.8], False),
                            ([0.0, 0.0, 1.0], True), ([-0.6, 0.0, 0.8], True),
                            ([0.0, 0.0, 1.0], False)):
                qs.append({"position": [0.0, 0.0, -3.0], "normal": N,
                           "material": m["name"], "back": back})
        for lv in (False, True):
            G("shininess0_two%d_lv%d" % (two, lv), {"two_sided": two, "local_viewer": lv},
              lights, m0, [dict(q) for q in qs], ["shininess0"] * len(qs))

    # spot exactly on the cone's edge: cutoff 0 on the axis (t = 1 = cos 0), cutoff 90
    # on the plane through the apex (t = 0 = cos 90)
    sm = [mat("e", 10.0)]
    for e in (0.0, 2.0):
        lights = [{"type": "spot", "position": [0.0, 5.0, -3.0],
                   "direction": [0.0, -2.0, 0.0], "cutoff": 0.0, "exponent": e,
                   "ambient": W(0.1), "diffuse": W(0.5), "specular": W(0.3),
                   "attenuation": [1.0, 0.0, 0.0]},
                  {"type": "spot", "position": [-4.0, 0.0, -3.0],
                   "direction": [0.0, -1.0, 0.0], "cutoff": 90.0, "exponent": e,
                   "ambient": W(0.1), "diffuse": W(0.4), "specular": W(0.2),
                   "attenuation": [1.0, 0.1, 0.0]}]
        qs = [{"position": [0.0, 0.0, -3.0], "normal": [-1.0, 1.0, 0.5],
               "material": "e", "back": False},
              {"position": [0.0, 0.0, -3.0], "normal": [-1.0, 2.0, 3.0],
               "material": "e", "back": False}]
        G("spot_edge_exp%g" % e, {}, lights, sm, qs, ["spot_edge"] * len(qs))

    # cutoff 90 and exponent 0, away from the edge; cutoff 180 spots; exponent 128
    lights = [{"type": "spot", "position": [0.0, 4.0, -4.0], "direction": [0.0, -1.0, 0.0],
               "cutoff": 90.0, "exponent": 0.0, "ambient": W(0.05), "diffuse": W(0.3),
               "specular": W(0.3), "attenuation": [1.0, 0.05, 0.01]},
              {"type": "spot", "position": [2.0, 3.0, -1.0], "direction": [-0.5, -1.0, -1.0],
               "cutoff": 180.0, "exponent": 50.0, "ambient": W(0.05), "diffuse": W(0.3),
               "specular": W(0.3), "attenuation": [1.0, 0.0, 0.02]},
              {"type": "spot", "position": [-2.0, 2.0, 0.0], "direction": [0.5, -0.5, -1.0],
               "cutoff": 60.0, "exponent": 128.0, "ambient": W(0.05), "diffuse": W(0.3),
               "specular": W(0.3), "attenuation": [0.5, 0.0, 0.0]}]
    qs = []
    for i in range(40):
        P = [rng.uniform(-3, 3), rng.uniform(-3, 5), rng.uniform(-8, -2)]
        qs.append({"position": P, "normal": rand_dir(rng),
                   "material": mats[i % len(mats)]["name"], "back": False})
    g_model = {"local_viewer": True}
    qs = [q for q in qs if case_ok(dict({"local_viewer": True, "two_sided": False}),
                                   lights, next(m for m in mats if m["name"] == q["material"]),
                                   q)]
    G("cutoff90_exp0", g_model, lights, mats, qs, ["cutoff90_exp0"] * len(qs))

    # d = 0: a light exactly at the shaded point, next to an ordinary light
    P = [0.5, 0.25, -3.0]
    base = {"type": "directional", "direction": [0.2, -1.0, -0.4], "ambient": W(0.05),
            "diffuse": W(0.3), "specular": W(0.3)}
    at_p = [("point", 180.0, [1.0, 0.0, 0.0]), ("point", 180.0, [2.0, 0.5, 0.25]),
            ("point", 180.0, [0.0, 1.0, 0.0]), ("spot", 180.0, [1.0, 0.0, 0.0]),
            ("spot", 180.0, [2.0, 0.0, 0.0]), ("spot", 45.0, [1.0, 0.0, 0.0]),
            ("spot", 45.0, [2.0, 0.0, 0.0]), ("spot", 90.0, [1.0, 0.0, 0.1])]
    for kind, cutoff, att in at_p:
        li = {"type": kind, "position": P, "attenuation": att, "ambient": [0.2, 0.15, 0.1],
              "diffuse": W(0.4), "specular": W(0.4)}
        if kind == "spot":
            li.update(direction=[0.0, 0.0, -1.0], cutoff=cutoff, exponent=1.0)
        qs = [{"position": P, "normal": [0.0, 0.3, 1.0], "material": m["name"],
               "back": False} for m in mats[:3]]
        G("d0_%s%g_%s" % (kind, cutoff, "_".join("%g" % a for a in att)),
          {}, [base, li], mats[:3], qs, ["d0"] * len(qs))

    # 8 lights of every type, two-sided with back materials, every query back and front
    lights = [rand_light(rng, k) for k in ["directional", "point", "spot"] * 2 +
              ["point", "spot"]]
    bm = [rand_material(rng, "b%d" % i, True) for i in range(4)]
    g = {"model": {"ambient": [0.1, 0.1, 0.1, 1.0], "local_viewer": True,
                   "two_sided": True, "separate_specular": True},
         "lights": lights, "materials": bm}
    qs = []
    by = {m["name"]: m for m in bm}
    while len(qs) < 60:
        q = rand_query(rng, lights, bm)
        if (case_ok(g["model"], lights, by[q["material"]], dict(q, back=False)) and
                case_ok(g["model"], lights, by[q["material"]], dict(q, back=True))):
            qs.append(dict(q, back=False))
            qs.append(dict(q, back=True))
    G("eight_lights_two_sided", g["model"], lights, bm, qs, ["eight_lights"] * len(qs))
    return groups


def generate(n, seed):
    rng = random.Random(seed)
    groups = hard_groups(rng)
    count = sum(len(g["queries"]) for g in groups)
    i = 0
    while count < n:
        nq = min(rng.randint(10, 40), n - count)
        g = random_group(rng, nq)
        g["name"] = "random%03d" % i
        i += 1
        groups.append(g)
        count += len(g["queries"])
    for g in groups:
        scale_group(g)
    return groups


# ---------------------------------------------------------------------------
# raylit files
# ---------------------------------------------------------------------------

def tf(x):
    r = repr(float(x))
    if r in ("inf", "-inf", "nan"):
        raise ValueError("non-finite number in a scene")
    return r


def tv(v):
    return "[" + ", ".join(tf(x) for x in v) + "]"


def scene_toml(g):
    m = g["model"]
    out = ["# generated by tools/mesa-conformance/run.py, group %s" % g["name"],
           "[image]", "width = 1", "height = 1", "",
           "[camera]", 'type = "perspective"', "position = [0.0, 0.0, 0.0]",
           "look_at = [0.0, 0.0, -1.0]", "up = [0.0, 1.0, 0.0]", "fov = 45.0", "",
           "[shading]", 'mode = "lit"', 'model = "blinn"',
           "ambient = %s" % tv(m["ambient"]),
           "local_viewer = %s" % str(m["local_viewer"]).lower(),
           "two_sided = %s" % str(m["two_sided"]).lower(),
           "separate_specular = %s" % str(m["separate_specular"]).lower(), ""]
    for li in g["lights"]:
        out += ["[[light]]", 'type = "%s"' % li["type"]]
        if li["type"] != "directional":
            out.append("position = %s" % tv(li["position"]))
        if li["type"] != "point":
            out.append("direction = %s" % tv(li["direction"]))
        for k in ("ambient", "diffuse", "specular"):
            out.append("%s = %s" % (k, tv(li[k])))
        if li["type"] != "directional":
            out.append("attenuation = %s" % tv(li["attenuation"]))
        if li["type"] == "spot":
            out.append("cutoff = %s" % tf(li["cutoff"]))
            out.append("exponent = %s" % tf(li["exponent"]))
        out.append("")
    for mat in g["materials"]:
        out += ["[[material]]", "name = %s" % json.dumps(mat["name"])]
        for k in ("ambient", "diffuse", "specular", "emission"):
            out.append("%s = %s" % (k, tv(mat[k])))
        out.append("shininess = %s" % tf(mat["shininess"]))
        if mat.get("back"):
            items = []
            for k, v in mat["back"].items():
                items.append("%s = %s" % (k, tf(v) if k == "shininess" else tv(v)))
            out.append("back = { %s }" % ", ".join(items))
        out.append("")
    return "\n".join(out)


def cases_jsonl(g):
    return "".join(json.dumps({"position": q["position"], "normal": q["normal"],
                               "material": q["material"], "back": bool(q["back"])}) + "\n"
                   for q in g["queries"])


def run_raylit(raylit, scene, cases, nq, extra=()):
    try:
        p = subprocess.run([raylit, "shade", scene, "--input", cases] + list(extra),
                           capture_output=True, text=True, timeout=300)
    except OSError as e:
        return None, "cannot run %s: %s" % (raylit, e)
    except subprocess.TimeoutExpired:
        return None, "raylit shade timed out"
    if p.returncode != 0:
        return None, "raylit shade exited %d: %s" % (p.returncode, p.stderr.strip()[:2000])
    lines = [ln for ln in p.stdout.splitlines() if ln.strip()]
    if len(lines) != nq:
        return None, "raylit shade printed %d lines for %d queries" % (len(lines), nq)
    out = []
    for ln in lines:
        try:
            out.append(json.loads(ln))
        except ValueError:
            out.append({"error": "unparsable output line: %r" % ln[:200]})
    return out, None


# ---------------------------------------------------------------------------
# comparison
# ---------------------------------------------------------------------------

def tolerance(value, n):
    return 1e-5 * max(1.0, abs(value)) * max(1.0, n / 32.0)


class Stats:
    def __init__(self, title):
        self.title = title
        self.n = 0
        self.failures = []          # (case, field, detail)
        self.worst = {}             # field -> (ratio, err, tol, got, ref, case, channel)

    def compare(self, case, field, got, ref, n, ref_for_tol=None):
        """got/ref: lists of floats (got may be None). True if within tolerance."""
        if got is None or len(got) < len(ref):
            self.failures.append((case, field, "missing %s" % field))
            return False
        ok = True
        for k, r in enumerate(ref):
            g = got[k]
            tol = tolerance(r, n)
            if not (isinstance(g, (int, float)) and math.isfinite(g)):
                err, ratio = float("inf"), float("inf")
            else:
                err = abs(g - r)
                ratio = err / tol
            w = self.worst.get(field)
            if w is None or ratio > w[0]:
                self.worst[field] = (ratio, err, tol, g, r, case, k)
            if ratio > 1.0:
                ok = False
        if not ok:
            self.failures.append((case, field, "%s: got %s, expected %s"
                                  % (field, fmt(got), fmt(ref))))
        return ok


def fmt(v):
    if v is None:
        return "None"
    return "[" + ", ".join("%.9g" % x if isinstance(x, (int, float)) else repr(x)
                           for x in v) + "]"


def describe(case, verbose=True):
    g, qi = case["group"], case["index"]
    q = g["queries"][qi]
    mat = next(m for m in g["materials"] if m["name"] == q["material"])
    s = ["    group %s, query #%d, tag %s%s" % (g["name"], qi, g["tags"][qi],
                                                (", known Mesa departure: " +
                                                 ", ".join(sorted(case["departs"])))
                                                if case["departs"] else "")]
    s.append("    query    %s" % json.dumps(q))
    s.append("    model    %s" % json.dumps(g["model"]))
    s.append("    material %s" % json.dumps(mat))
    if verbose:
        for li in g["lights"]:
            s.append("    light    %s" % json.dumps(li))
    return "\n".join(s)


def report(stats, fields, out, verbose=False, word="failures"):
    ncase = len({(id(c["group"]), c["index"]) for c, _, _ in stats.failures})
    print("%s: %d cases, %d %s" % (stats.title, stats.n, ncase, word), file=out)
    for f in fields:
        w = stats.worst.get(f)
        if w is None:
            continue
        ratio, err, tol, g, r, case, k = w
        print("  worst %-9s err %.3g (tol %.3g, %.3g x tol), channel %d: got %.9g, "
              "reference %.9g" % (f, err, tol, ratio, k, g, r), file=out)
        print(describe(case, verbose=verbose and ratio > 1.0), file=out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--raylit", default=DEFAULT_RAYLIT,
                    help="path of the raylit binary (default %(default)s)")
    ap.add_argument("-n", "--cases", type=int, default=2500,
                    help="number of cases (hard cases included), default %(default)s")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--raylit-arg", action="append", default=[], metavar="ARG",
                    help="extra argument for `raylit shade` (repeatable), e.g. a "
                         "precision flag")
    ap.add_argument("--self-check", action="store_true",
                    help="compare Mesa with the float64 `docs/lighting.md` evaluator only")
    ap.add_argument("--clamp", action="store_true",
                    help="keep OpenGL's default [0,1] vertex colour clamp in Mesa")
    ap.add_argument("--keep", metavar="DIR",
                    help="write the scene and case files to DIR and keep them")
    ap.add_argument("--max-failures", type=int, default=10,
                    help="failures printed in full (default 10)")
    ap.add_argument("--strict-skip", action="store_true",
                    help="exit 3 instead of 0 when Mesa cannot be loaded")
    args = ap.parse_args(argv)

    if not args.self_check and not os.path.exists(args.raylit):
        print("error: raylit binary not found at %s (build it with cargo build "
              "--release, or pass --raylit, or use --self-check)" % args.raylit,
              file=sys.stderr)
        return 2

    try:
        mesa = mesa_shade.Mesa(clamp=args.clamp)
    except Exception as e:   # MesaUnavailable, or whatever a broken install raises
        print("skipped: Mesa fixed-function reference unavailable: %s" % e)
        return 3 if args.strict_skip else 0

    groups = generate(args.cases, args.seed)
    ncases = sum(len(g["queries"]) for g in groups)
    print("Mesa %s (%s); %d cases in %d groups, seed %d" %
          (mesa.version, mesa.renderer, ncases, len(groups), args.seed))

    tmp = args.keep or tempfile.mkdtemp(prefix="raylit-mesa-")
    os.makedirs(tmp, exist_ok=True)

    self_stats = Stats("Mesa vs float64 `docs/lighting.md` (outside known Mesa departures)")
    dep_stats = Stats("Mesa vs float64 `docs/lighting.md` on the known-departure cases")
    ray_stats = Stats("raylit vs reference (Mesa; `docs/lighting.md` on known Mesa departures)")
    ray_f64 = Stats("raylit vs float64 `docs/lighting.md` (information)")
    raylit_error = None
    raylit_answered = 0
    dep_count = {}
    dep_shown = {}

    for g in groups:
        by_name = {m["name"]: m for m in g["materials"]}
        mesa_res = mesa.shade_group(g["model"], g["lights"], g["materials"],
                                    g["queries"])
        refs = evaluate_group(g)
        ray_res = None
        if not args.self_check:
            base = os.path.join(tmp, g["name"])
            with open(base + ".toml", "w") as fh:
                fh.write(scene_toml(g))
            with open(base + ".jsonl", "w") as fh:
                fh.write(cases_jsonl(g))
            ray_res, err = run_raylit(args.raylit, base + ".toml", base + ".jsonl",
                                      len(g["queries"]), args.raylit_arg)
            if err:
                raylit_error = raylit_error or "group %s: %s" % (g["name"], err)
            else:
                raylit_answered += 1
        for qi, q in enumerate(g["queries"]):
            mat = by_name[q["material"]]
            back = bool(q["back"]) and g["model"]["two_sided"]
            n = float(resolve_material(mat, back)["shininess"])
            departs = case_tags(g["model"], g["lights"], mat, q)
            case = {"group": g, "index": qi, "departs": departs}
            for t in departs:
                dep_count[t] = dep_count.get(t, 0) + 1
            mr, fr = mesa_res[qi], refs[qi]
            st = dep_stats if departs else self_stats
            st.n += 1
            differs = False
            for f in FIELDS:
                if not st.compare(case, f, mr[f], fr[f], n):
                    differs = True
            for t in departs:
                dep_shown[t] = dep_shown.get(t, 0) + (1 if differs else 0)
            if "primary" in mr:
                prim = [fr["color"][k] - fr["specular"][k] for k in range(3)]
                st.compare(case, "primary", mr["primary"][:3], prim, n)
            if args.self_check:
                continue
            ray_stats.n += 1
            ray_f64.n += 1
            if ray_res is None:
                ray_stats.failures.append((case, "error", "raylit failed on this "
                                           "group: %s" % err))
                continue
            rr = ray_res[qi]
            if "error" in rr:
                ray_stats.failures.append((case, "error", "raylit: %s" % rr["error"]))
                continue
            for f in FIELDS:
                ref = fr[f] if departs else mr[f]
                ray_stats.compare(case, f, rr.get(f), ref, n)
                ray_f64.compare(case, f, rr.get(f), fr[f], n)

    fields = list(FIELDS) + ["primary"]
    print("comparing per channel: color (rgba), emission, ambient, diffuse, specular "
          "(rgb)%s; tolerance 1e-5 * max(1,|v|) * max(1, n/32)" %
          (", primary (Mesa's GL_SEPARATE_SPECULAR_COLOR primary colour vs "
           "color - specular)"))
    if args.clamp:
        print("Mesa: OpenGL's default vertex colour clamp kept (--clamp)")
    print("known Mesa departures (reference for raylit there: float64 `docs/lighting.md`):")
    for t in sorted(DEPARTURES):
        print("  %-22s %4d cases, Mesa differs from `docs/lighting.md` in %d: %s"
              % (t, dep_count.get(t, 0), dep_shown.get(t, 0), DEPARTURES[t]))
    print()
    report(self_stats, fields, sys.stdout, verbose=args.self_check)
    print()
    report(dep_stats, fields, sys.stdout, word="differ (as documented)")
    failures = list(self_stats.failures) if args.self_check else []
    if not args.self_check:
        print()
        if raylit_error:
            print("raylit failed (first failing group): %s" % raylit_error)
        report(ray_stats, FIELDS, sys.stdout, verbose=True)
        print()
        report(ray_f64, FIELDS, sys.stdout)
        failures = list(ray_stats.failures)
        if self_stats.failures:
            print("\nwarning: Mesa and the float64 evaluator disagree on %d cases outside "
                  "the known departures (see the first table)" % len(self_stats.failures))
    if failures:
        print("\nfailures (first %d of %d):" % (min(args.max_failures, len(failures)),
                                                len(failures)))
        for case, field, detail in failures[:args.max_failures]:
            print("  %s" % detail)
            print(describe(case))
    if args.keep:
        print("\ncase files kept in %s" % tmp)
    else:
        shutil.rmtree(tmp, ignore_errors=True)
    print()
    nfail = len({(id(c["group"]), c["index"]) for c, _, _ in failures})
    print("%d passed, %d failed" % (ncases - nfail, nfail))
    if not args.self_check and raylit_answered == 0:
        print("raylit answered no group: %s" % raylit_error)
        return 2
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
