"""Mesa fixed-function lighting, driven headless through OSMesa + PyOpenGL, and a
float64 evaluator of `docs/lighting.md` (the definition raylit is held to).

Both take the same plain-dict description of a case, in raylit's own vocabulary:

  model    = {"ambient": [r,g,b,a], "local_viewer": bool, "two_sided": bool,
              "separate_specular": bool}
  light    = {"type": "point"|"directional"|"spot", "position": [x,y,z],
              "direction": [x,y,z], "ambient": [r,g,b], "diffuse": [r,g,b],
              "specular": [r,g,b], "attenuation": [kc,kl,kq], "cutoff": deg,
              "exponent": x}
  material = {"name": str, "ambient": [r,g,b], "diffuse": [r,g,b,a],
              "specular": [r,g,b], "emission": [r,g,b], "shininess": n,
              "back": {...same keys, missing ones inherit the front's...}}
  query    = {"position": [x,y,z], "normal": [x,y,z], "material": name,
              "back": bool}

The eye is at the origin looking down -Z with up +Y, so world space is OpenGL's eye
space: the modelview matrix is the identity and the viewer at infinity is (0,0,1).

Results are dicts {"color": [r,g,b,a], "emission": [r,g,b], "ambient": [r,g,b],
"diffuse": [r,g,b], "specular": [r,g,b]} (Mesa adds "primary" = the primary colour
with GL_SEPARATE_SPECULAR_COLOR, when that is on in the model).

OpenGL clamps fixed-function vertex colours to [0, 1]. Mesa(clamp=False), the default,
turns that clamp off with glClampColor(GL_CLAMP_VERTEX_COLOR, GL_FALSE); run.py also keeps
every unclamped channel below 1 (it scales the lights down), so the comparison holds for
OpenGL's default clamped pipeline too (run.py --clamp checks exactly that).

Usage as a script (one case as JSON on stdin, prints Mesa's and the f64 results):
  echo '{"model":..., "lights":[...], "materials":[...], "queries":[...]}' \
      | python3 mesa_shade.py
"""

import ctypes
import json
import math
import os
import sys

FIELDS = ("color", "emission", "ambient", "diffuse", "specular")
MATERIAL_DEFAULTS = {
    "ambient": [0.2, 0.2, 0.2],
    "diffuse": [0.8, 0.8, 0.8, 1.0],
    "specular": [0.0, 0.0, 0.0],
    "emission": [0.0, 0.0, 0.0],
    "shininess": 0.0,
}
LIGHT_DEFAULTS = {
    "position": [0.0, 0.0, 0.0],
    "direction": [0.0, 0.0, -1.0],
    "ambient": [0.0, 0.0, 0.0],
    "diffuse": [1.0, 1.0, 1.0],
    "specular": [1.0, 1.0, 1.0],
    "attenuation": [1.0, 0.0, 0.0],
    "cutoff": 180.0,
    "exponent": 0.0,
}


def rgba(c, alpha=1.0):
    c = [float(x) for x in c]
    return c + [alpha] if len(c) == 3 else c


def resolve_material(mat, back):
    """The material's front side, or its back side (missing keys from the front)."""
    front = dict(MATERIAL_DEFAULTS)
    front.update({k: v for k, v in mat.items() if k in MATERIAL_DEFAULTS})
    front["diffuse"] = rgba(front["diffuse"])
    if not back:
        return front
    side = dict(front)
    side.update({k: v for k, v in (mat.get("back") or {}).items()
                 if k in MATERIAL_DEFAULTS})
    side["diffuse"] = rgba(side["diffuse"])
    return side


def full_light(light):
    out = dict(LIGHT_DEFAULTS)
    out.update(light)
    return out


# ---------------------------------------------------------------------------
# float64 evaluation of `docs/lighting.md`
# ---------------------------------------------------------------------------

def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def _norm(a):
    n = math.sqrt(_dot(a, a))
    return [a[0] / n, a[1] / n, a[2] / n], n


def cos_cutoff(c):
    """cos of the cutoff in degrees; 90 degrees is exactly 0 (`docs/lighting.md`: a point on a
    90-degree cone's edge plane is on the edge, and the edge is lit)."""
    if c == 90.0:
        return 0.0
    return math.cos(math.radians(c))


def powf(x, y):
    """x^y with 0^0 = 1 (`docs/lighting.md`)."""
    if y == 0.0:
        return 1.0
    if x <= 0.0:
        return 0.0
    return x ** y


def reference_shade(model, lights, material, query, eye=(0.0, 0.0, 0.0)):
    """`docs/lighting.md`, model = "blinn", in float64. Returns the components."""
    back = bool(query.get("back", False)) and bool(model.get("two_sided", False))
    m = resolve_material(material, back)
    P = [float(x) for x in query["position"]]
    N, _ = _norm([float(x) for x in query["normal"]])
    if back:
        N = [-N[0], -N[1], -N[2]]
    if model.get("local_viewer", True):
        V, _ = _norm(_sub(list(eye), P))
    else:
        V = [0.0, 0.0, 1.0]
    a_cs = rgba(model.get("ambient", [0.2, 0.2, 0.2, 1.0]))
    a_cm, d_cm, s_cm, e_cm = m["ambient"], m["diffuse"], m["specular"], m["emission"]
    n = float(m["shininess"])
    emission = [float(e_cm[k]) for k in range(3)]
    ambient = [a_cm[k] * a_cs[k] for k in range(3)]
    diffuse = [0.0, 0.0, 0.0]
    specular = [0.0, 0.0, 0.0]
    for light in lights:
        if not light.get("enabled", True):
            continue
        li = full_light(light)
        kind = li["type"]
        a_cl, d_cl, s_cl = li["ambient"], li["diffuse"], li["specular"]
        if kind == "directional":
            L, _ = _norm([-float(x) for x in li["direction"]])
            att = 1.0
            spot = 1.0
        else:
            kc, kl, kq = (float(x) for x in li["attenuation"])
            cutoff = float(li["cutoff"]) if kind == "spot" else 180.0
            D = _sub(li["position"], P)
            d = math.sqrt(_dot(D, D))
            if d == 0.0:
                # `docs/lighting.md`: only the ambient term / kc, for a point light or a
                # 180-degree spot with kc > 0; nothing otherwise.
                if cutoff == 180.0 and kc > 0.0:
                    for k in range(3):
                        ambient[k] += a_cm[k] * a_cl[k] / kc
                continue
            L = [D[0] / d, D[1] / d, D[2] / d]
            att = 1.0 / (kc + kl * d + kq * d * d)
            if cutoff == 180.0:
                spot = 1.0
            else:
                S, _ = _norm([float(x) for x in li["direction"]])
                t = -_dot(L, S)
                spot = powf(t, float(li["exponent"])) if t >= cos_cutoff(cutoff) else 0.0
        f = att * spot
        nl = _dot(N, L)
        ndl = max(nl, 0.0)
        if nl > 0.0:
            H, hn = _norm([L[0] + V[0], L[1] + V[1], L[2] + V[2]]) if any(
                L[k] + V[k] != 0.0 for k in range(3)) else ([0.0, 0.0, 0.0], 0.0)
            spec = powf(max(_dot(N, H), 0.0), n)
        else:
            spec = 0.0
        for k in range(3):
            ambient[k] += f * a_cm[k] * a_cl[k]
            diffuse[k] += f * ndl * d_cm[k] * d_cl[k]
            specular[k] += f * spec * s_cm[k] * s_cl[k]
    color = [emission[k] + ambient[k] + diffuse[k] + specular[k] for k in range(3)]
    color.append(float(d_cm[3]))
    return {"color": color, "emission": emission, "ambient": ambient,
            "diffuse": diffuse, "specular": specular}


# ---------------------------------------------------------------------------
# Mesa
# ---------------------------------------------------------------------------

class MesaUnavailable(Exception):
    pass


_GL = None


def _load():
    global _GL
    if _GL is not None:
        return _GL
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    if os.environ["PYOPENGL_PLATFORM"] != "osmesa":
        raise MesaUnavailable("PYOPENGL_PLATFORM must be osmesa, is %r"
                              % os.environ["PYOPENGL_PLATFORM"])
    try:
        from OpenGL import GL, osmesa  # noqa: F401
        from OpenGL.raw.GL.VERSION import GL_1_0 as R
    except Exception as e:  # ImportError, or PyOpenGL failing to find libOSMesa
        raise MesaUnavailable("cannot load PyOpenGL with OSMesa (pip install PyOpenGL; "
                              "apt-get install libosmesa6): %s: %s"
                              % (type(e).__name__, e))
    _GL = (GL, osmesa, R)
    return _GL


class Mesa:
    """One OSMesa context; lighting evaluated through GL_FEEDBACK."""

    VIEW = 64            # viewport size; the shaded point maps to its centre
    TRI = 0.5            # offset of the triangle's other two vertices (ortho half-size 1)
    FEEDBACK_FLOATS = 1 << 20

    def __init__(self, clamp=False):
        """clamp=False turns off GL_CLAMP_VERTEX_COLOR (glClampColor, GL 3.0), so that
        feedback returns the unclamped lit colour (values > 1, and NaN, stay visible);
        clamp=True keeps OpenGL's default [0, 1] clamp of fixed-function colours."""
        GL, osmesa, R = _load()
        self.GL, self.osmesa, self.R = GL, osmesa, R
        try:
            ctx = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)
        except Exception as e:
            raise MesaUnavailable("OSMesaCreateContextExt failed: %s: %s"
                                  % (type(e).__name__, e))
        if not ctx:
            raise MesaUnavailable("OSMesaCreateContextExt returned NULL")
        self.ctx = ctx
        self.pixels = (ctypes.c_ubyte * (self.VIEW * self.VIEW * 4))()
        if not osmesa.OSMesaMakeCurrent(ctx, self.pixels, GL.GL_UNSIGNED_BYTE,
                                        self.VIEW, self.VIEW):
            raise MesaUnavailable("OSMesaMakeCurrent failed")
        self.version = GL.glGetString(GL.GL_VERSION).decode()
        self.renderer = GL.glGetString(GL.GL_RENDERER).decode()
        self.max_lights = int(GL.glGetIntegerv(GL.GL_MAX_LIGHTS))
        self.fb = (ctypes.c_float * self.FEEDBACK_FLOATS)()
        GL.glViewport(0, 0, self.VIEW, self.VIEW)
        GL.glDisable(GL.GL_CULL_FACE)
        GL.glShadeModel(GL.GL_SMOOTH)
        GL.glEnable(GL.GL_NORMALIZE)
        GL.glEnable(GL.GL_LIGHTING)
        GL.glDisable(GL.GL_COLOR_MATERIAL)
        self.clamp = clamp
        if not clamp:
            try:
                GL.glClampColor(GL.GL_CLAMP_VERTEX_COLOR, GL.GL_FALSE)
            except Exception as e:
                raise MesaUnavailable("glClampColor(GL_CLAMP_VERTEX_COLOR) failed: %s" % e)

    # -- state ---------------------------------------------------------------
    def _set_model(self, model, separate):
        GL = self.GL
        GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT,
                          rgba(model.get("ambient", [0.2, 0.2, 0.2, 1.0])))
        GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER,
                         1 if model.get("local_viewer", True) else 0)
        GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE,
                         1 if model.get("two_sided", False) else 0)
        GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL,
                         GL.GL_SEPARATE_SPECULAR_COLOR if separate
                         else GL.GL_SINGLE_COLOR)

    def _set_lights(self, lights):
        GL = self.GL
        GL.glMatrixMode(GL.GL_MODELVIEW)
        GL.glLoadIdentity()   # GL_POSITION / GL_SPOT_DIRECTION go through it
        lights = [full_light(li) for li in lights if li.get("enabled", True)]
        if len(lights) > self.max_lights:
            raise ValueError("Mesa has only %d lights" % self.max_lights)
        for i in range(self.max_lights):
            gl_light = GL.GL_LIGHT0 + i
            if i >= len(lights):
                GL.glDisable(gl_light)
                continue
            li = lights[i]
            GL.glEnable(gl_light)
            GL.glLightfv(gl_light, GL.GL_AMBIENT, rgba(li["ambient"]))
            GL.glLightfv(gl_light, GL.GL_DIFFUSE, rgba(li["diffuse"]))
            GL.glLightfv(gl_light, GL.GL_SPECULAR, rgba(li["specular"]))
            kc, kl, kq = (float(x) for x in li["attenuation"])
            if li["type"] == "directional":
                d = li["direction"]
                GL.glLightfv(gl_light, GL.GL_POSITION,
                             [-float(d[0]), -float(d[1]), -float(d[2]), 0.0])
                kc, kl, kq = 1.0, 0.0, 0.0
            else:
                p = li["position"]
                GL.glLightfv(gl_light, GL.GL_POSITION,
                             [float(p[0]), float(p[1]), float(p[2]), 1.0])
            GL.glLightf(gl_light, GL.GL_CONSTANT_ATTENUATION, kc)
            GL.glLightf(gl_light, GL.GL_LINEAR_ATTENUATION, kl)
            GL.glLightf(gl_light, GL.GL_QUADRATIC_ATTENUATION, kq)
            if li["type"] == "spot":
                s = li["direction"]
                GL.glLightfv(gl_light, GL.GL_SPOT_DIRECTION,
                             [float(s[0]), float(s[1]), float(s[2])])
                GL.glLightf(gl_light, GL.GL_SPOT_CUTOFF, float(li["cutoff"]))
                GL.glLightf(gl_light, GL.GL_SPOT_EXPONENT, float(li["exponent"]))
            else:
                GL.glLightfv(gl_light, GL.GL_SPOT_DIRECTION, [0.0, 0.0, -1.0])
                GL.glLightf(gl_light, GL.GL_SPOT_CUTOFF, 180.0)
                GL.glLightf(gl_light, GL.GL_SPOT_EXPONENT, 0.0)

    def _set_material(self, face, m, variant):
        GL = self.GL
        z = [0.0, 0.0, 0.0, 1.0]
        amb, dif, spe, emi = (rgba(m["ambient"]), rgba(m["diffuse"]),
                              rgba(m["specular"]), rgba(m["emission"]))
        if variant == "emission":
            amb, dif, spe = z, [0.0, 0.0, 0.0, dif[3]], z
        elif variant == "ambient":
            emi, dif, spe = z, [0.0, 0.0, 0.0, dif[3]], z
        elif variant == "diffuse":
            emi, amb, spe = z, z, z
        elif variant == "specular":
            emi, amb, dif = z, z, [0.0, 0.0, 0.0, dif[3]]
        GL.glMaterialfv(face, GL.GL_AMBIENT, amb)
        GL.glMaterialfv(face, GL.GL_DIFFUSE, dif)
        GL.glMaterialfv(face, GL.GL_SPECULAR, spe)
        GL.glMaterialfv(face, GL.GL_EMISSION, emi)
        GL.glMaterialf(face, GL.GL_SHININESS, float(m["shininess"]))

    # -- evaluation ----------------------------------------------------------
    def _run(self, model, materials, queries, variant, separate):
        """Evaluates `variant` of every query; returns a list of rgba (or None)."""
        GL, R = self.GL, self.R
        self._set_model(model, separate)
        by_name = {m["name"]: m for m in materials}
        R.glFeedbackBuffer(self.FEEDBACK_FLOATS, GL.GL_3D_COLOR, self.fb)
        R.glRenderMode(GL.GL_FEEDBACK)
        h = self.TRI
        for qi, q in enumerate(queries):
            mat = by_name[q["material"]]
            self._set_material(GL.GL_FRONT, resolve_material(mat, False), variant)
            self._set_material(GL.GL_BACK, resolve_material(mat, True), variant)
            x, y, z = (float(c) for c in q["position"])
            # An orthographic box centred on the point: it maps to the viewport's
            # centre at depth 0.5 and the small triangle is never clipped.
            GL.glMatrixMode(GL.GL_PROJECTION)
            GL.glLoadIdentity()
            GL.glOrtho(x - 1.0, x + 1.0, y - 1.0, y + 1.0, -z - 1.0, -z + 1.0)
            GL.glMatrixMode(GL.GL_MODELVIEW)
            GL.glLoadIdentity()
            R.glPassThrough(float(qi))
            nx, ny, nz = (float(c) for c in q["normal"])
            # counter-clockwise (front-facing) or clockwise (back-facing) in the window
            if q.get("back", False):
                others = ((x, y + h), (x + h, y))
            else:
                others = ((x + h, y), (x, y + h))
            GL.glBegin(GL.GL_TRIANGLES)
            GL.glNormal3f(nx, ny, nz)
            GL.glVertex3f(x, y, z)
            for (ox, oy) in others:
                GL.glVertex3f(ox, oy, z)
            GL.glEnd()
        count = R.glRenderMode(GL.GL_RENDER)
        if count < 0:
            raise RuntimeError("feedback buffer overflow")
        return self._parse(count, len(queries))

    def _parse(self, count, nq):
        GL = self.GL
        fb = self.fb
        out = [None] * nq
        cur = None
        i = 0
        centre = self.VIEW / 2.0
        while i < count:
            tok = int(fb[i])
            i += 1
            if tok == GL.GL_PASS_THROUGH_TOKEN:
                cur = int(fb[i])
                i += 1
            elif tok in (GL.GL_POLYGON_TOKEN,):
                n = int(fb[i])
                i += 1
                for _ in range(n):
                    v = fb[i:i + 7]
                    i += 7
                    if abs(v[0] - centre) < 1e-3 and abs(v[1] - centre) < 1e-3:
                        out[cur] = [float(c) for c in v[3:7]]
            elif tok in (GL.GL_POINT_TOKEN, GL.GL_BITMAP_TOKEN,
                         GL.GL_DRAW_PIXEL_TOKEN, GL.GL_COPY_PIXEL_TOKEN):
                i += 7
            elif tok in (GL.GL_LINE_TOKEN, GL.GL_LINE_RESET_TOKEN):
                i += 14
            else:
                raise RuntimeError("unexpected feedback token %r" % tok)
        return out

    def shade_group(self, model, lights, materials, queries, components=True):
        """Mesa's lit colour for each query (and, with components=True, each term
        obtained by zeroing the other material terms). All queries share the model,
        lights and material list."""
        self._set_lights(lights)
        variants = FIELDS if components else ("color",)
        res = [dict() for _ in queries]
        for var in variants:
            vals = self._run(model, materials, queries, var, separate=False)
            for r, v in zip(res, vals):
                if v is None:
                    r[var] = None
                else:
                    r[var] = v if var == "color" else v[:3]
        if model.get("separate_specular", False):
            vals = self._run(model, materials, queries, "color", separate=True)
            for r, v in zip(res, vals):
                r["primary"] = v
        return res


def main():
    case = json.load(sys.stdin)
    mesa = Mesa()
    print("# %s / %s" % (mesa.version, mesa.renderer))
    got = mesa.shade_group(case["model"], case["lights"], case["materials"],
                           case["queries"])
    by_name = {m["name"]: m for m in case["materials"]}
    for q, g in zip(case["queries"], got):
        ref = reference_shade(case["model"], case["lights"], by_name[q["material"]], q)
        print(json.dumps({"query": q, "mesa": g, "f64": ref}))


if __name__ == "__main__":
    main()
