#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Renders a brickcast scene with VTK, so that its ray casters can be timed beside ours.

VTK (Debian's python3-vtk9: `bash tools/setup.sh --peers`) is X-only: without a DISPLAY the
script runs itself again under `xvfb-run`. It renders the scene with VTK's fixed-point CPU ray
caster (vtkFixedPointVolumeRayCastMapper, 2 threads) and its GPU ray caster
(vtkGPUVolumeRayCastMapper, on Mesa's llvmpipe here), times a warm-up frame and then N frames,
reads each image back and writes it as an EXR that `brickcast compare` reads (R, G, B, top row
first: the pixel means what a brickcast pixel means, emitted colour plus transmittance times the
background).

What is mapped, so that VTK sees brickcast's geometry and optics (docs/bench.md, "VTK as a peer"):
- voxels: the scene's volume as brickcast holds it (a generator is written out once with
  `brickcast convert --generate ... -o NAME.raw`; a raw volume is read as it is). The box is
  centred on the origin, longest side 1; voxel centres at box_min + (i + 1/2) * voxel. VTK
  renders point data only between the outermost voxel centres, so the volume gets one more voxel
  on each side holding its edge values (brickcast's clamp-to-edge) and six clipping planes on the
  box faces (for the GPU mapper half a voxel inside them: VTK 9.1 clips half a voxel outside the
  planes it is given).
- camera: position, focal point = look_at, view up; view angle = fov_y, or parallel projection
  with parallel scale = height / 2.
- transfer function: brickcast's is piecewise linear in emission E and absorption sigma. VTK
  takes an opacity per ScalarOpacityUnitDistance and a colour; both are resampled densely:
  opacity = 1 - exp(-sigma * u), colour = E / sigma, with u = the sample distance (the per-step
  opacity correction then has exponent 1 and loses no precision even where sigma * 1 would round
  opacity to 1). Where sigma = 0 but E > 0, VTK cannot emit; where E / sigma > 1, VTK's colour
  saturates: the tool says so, and the models do not agree there.
- integrator: fixed step h -> SetSampleDistance(h), no automatic adjustment, full image
  resolution, no jittering; linear interpolation; shading only where the scene asks (then VTK's
  Phong with its headlight differs from brickcast's model: report times, not errors).

Usage: tools/vtk_peer.py SCENE.json [--mapper fixed|gpu|both] [--runs 3] [--step H]
       [--shading scene|on|off] [--out DIR] [--reference REF.exr] [--brickcast BIN] [--json]
"""
import argparse
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TF_SAMPLES = 4096  # resampling of the transfer function, besides its own control points


def rerun_under_xvfb():
    """VTK needs an X server: run this script again under xvfb-run where there is none."""
    if os.environ.get("DISPLAY") or os.environ.get("BRICKCAST_VTK_PEER_XVFB"):
        return
    if not shutil.which("xvfb-run"):
        sys.exit("vtk_peer.py: no DISPLAY and no xvfb-run (bash tools/setup.sh installs xvfb)")
    env = dict(os.environ, BRICKCAST_VTK_PEER_XVFB="1")
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24 +extension GLX -nolisten tcp",
           "/usr/bin/python3", os.path.abspath(__file__)] + sys.argv[1:]
    sys.exit(subprocess.call(cmd, env=env))


# --- the scene's volume --------------------------------------------------------------------------

RAW_DTYPES = {"u8": "u1", "u16": "u2", "i16": "i2", "f32": "f4"}


def volume_voxels(scene, scene_dir, brickcast, work):
    """The scene's voxels as a numpy array (z, y, x), its spacing and a description."""
    import numpy as np
    v = scene["volume"]
    if "generator" in v:
        dims = v.get("dims")
        spec = v["generator"] + (":%dx%dx%d" % tuple(dims) if dims else "") + ":" + v.get("type", "f32")
        raw = os.path.join(work, "volume.raw")
        cmd = [brickcast, "convert", "--generate", spec, "-o", raw, "--json", "--no-progress", "--force"]
        if "spacing" in v:
            cmd += ["--spacing"] + [repr(float(s)) for s in v["spacing"]]
        out = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
        v = out["volume"]
        what = "generator " + spec
    elif "raw" in v:
        what = "raw " + v["raw"]
    else:
        sys.exit("vtk_peer.py: the scene's volume is a store: give it a raw volume instead "
                 "(`brickcast convert SOURCE -o NAME.raw --json` prints it; tools/bench_peer.sh "
                 "does so for bench/scenes/mri_head.json)")
    path = v["raw"] if os.path.isabs(v["raw"]) else os.path.join(scene_dir, v["raw"])
    nx, ny, nz = v["dims"]
    t = v.get("type", "u8")
    dtype = np.dtype(("<" if v.get("endian", "little") == "little" else ">") + RAW_DTYPES[t])
    data = np.fromfile(path, dtype=dtype, offset=int(v.get("offset", 0)), count=nx * ny * nz)
    if data.size != nx * ny * nz:
        sys.exit("vtk_peer.py: %s holds %d voxels, not %d" % (path, data.size, nx * ny * nz))
    if t == "i16":
        data = data.astype(np.float32)  # as brickcast stores i16
    return data.reshape(nz, ny, nx), [float(s) for s in v.get("spacing", [1, 1, 1])], what


# --- the transfer function -----------------------------------------------------------------------

def tf_eval(points, value):
    """brickcast's rule (src/render/transfer_function.h): linear between points, ends held."""
    def of(p):
        return list(p.get("emission", [0, 0, 0])) + [p.get("absorption", 0)]
    if value <= points[0]["value"]:
        return of(points[0])
    for a, b in zip(points, points[1:]):
        if value <= b["value"]:
            w = (value - a["value"]) / (b["value"] - a["value"])
            return [x + w * (y - x) for x, y in zip(of(a), of(b))]
    return of(points[-1])


def vtk_transfer_functions(vtk, points, unit):
    """VTK's colour and scalar opacity functions for brickcast's @p points at opacity unit
    distance @p unit, and the notes on values where the two models cannot agree."""
    lo, hi = points[0]["value"], points[-1]["value"]
    values = sorted({p["value"] for p in points} |
                    {lo + (hi - lo) * k / TF_SAMPLES for k in range(TF_SAMPLES + 1)})
    color, opacity = vtk.vtkColorTransferFunction(), vtk.vtkPiecewiseFunction()
    dark, bright = [], []  # values with emission but no absorption; colour above 1
    for x in values:
        r, g, b, sigma = tf_eval(points, x)
        if sigma > 0:
            c = [r / sigma, g / sigma, b / sigma]
            if max(c) > 1:
                bright.append(x)
            c = [min(1.0, y) for y in c]
        else:
            if max(r, g, b) > 0:
                dark.append(x)
            c = [0.0, 0.0, 0.0]
        color.AddRGBPoint(x, *c)
        opacity.AddPoint(x, -math.expm1(-sigma * unit))
    notes = []
    if dark:
        notes.append("emission without absorption at values %g..%g: VTK cannot emit without "
                     "opacity, so the images do not agree there" % (min(dark), max(dark)))
    if bright:
        notes.append("emission/absorption above 1 at values %g..%g: VTK's colour is clamped to 1 "
                     "(the fixed-point mapper keeps 15-bit colours), so the images do not agree "
                     "there" % (min(bright), max(bright)))
    return color, opacity, notes


# --- rendering -----------------------------------------------------------------------------------

def make_volume(vtk, voxels, spacing):
    """vtkImageData of @p voxels padded by their edge values, placed as brickcast places them,
    and the box brickcast renders."""
    import numpy as np
    from vtk.util import numpy_support
    nz, ny, nx = voxels.shape
    size = [nx * spacing[0], ny * spacing[1], nz * spacing[2]]
    extent = [s / max(size) for s in size]
    voxel = [extent[0] / nx, extent[1] / ny, extent[2] / nz]
    box_min = [-e / 2 for e in extent]
    padded = np.ascontiguousarray(np.pad(voxels, 1, mode="edge"))
    img = vtk.vtkImageData()
    img.SetDimensions(nx + 2, ny + 2, nz + 2)
    img.SetSpacing(*voxel)
    img.SetOrigin(*[m + 0.5 * v - v for m, v in zip(box_min, voxel)])
    arr = numpy_support.numpy_to_vtk(padded.ravel(), deep=1)
    arr.SetName("scalars")
    img.GetPointData().SetScalars(arr)
    return img, box_min, [-m for m in box_min], voxel


def box_planes(vtk, box_min, box_max):
    """Six planes keeping the inside of the box (VTK keeps the side the normals point to)."""
    planes = vtk.vtkPlaneCollection()
    for axis in range(3):
        for bound, sign in ((box_min, 1.0), (box_max, -1.0)):
            p = vtk.vtkPlane()
            origin, normal = [0.0] * 3, [0.0] * 3
            origin[axis], normal[axis] = bound[axis], sign
            p.SetOrigin(*origin)
            p.SetNormal(*normal)
            planes.AddItem(p)
    return planes


def make_mapper(vtk, kind, step):
    if kind == "fixed":
        m = vtk.vtkFixedPointVolumeRayCastMapper()
        m.SetNumberOfThreads(2)
        m.SetInteractiveSampleDistance(step)
    else:
        m = vtk.vtkGPUVolumeRayCastMapper()
        m.SetUseJittering(0)
    m.SetAutoAdjustSampleDistances(0)
    m.SetLockSampleDistanceToInputSpacing(0)
    m.SetSampleDistance(step)
    m.SetImageSampleDistance(1.0)
    m.SetMinimumImageSampleDistance(1.0)
    m.SetMaximumImageSampleDistance(1.0)
    m.SetBlendModeToComposite()
    return m


def set_camera(cam, c):
    cam.SetPosition(*c.get("position", [1.3, 0.9, 1.7]))
    cam.SetFocalPoint(*c.get("look_at", [0, 0, 0]))
    cam.SetViewUp(*c.get("up", [0, 1, 0]))
    cam.OrthogonalizeViewUp()
    if c.get("projection", "perspective") == "orthographic":
        cam.ParallelProjectionOn()
        cam.SetParallelScale(c.get("height", 1.5) / 2)
    else:
        cam.ParallelProjectionOff()
        cam.SetViewAngle(c.get("fov_y", 38))  # vertical, as fov_y


def read_back(vtk, window, width, height):
    """The window's RGB as floats, top row first, and how many bits it had."""
    import numpy as np
    from vtk.util import numpy_support
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.SetInputBufferTypeToRGB()
    grab.ReadFrontBufferOff()
    grab.ShouldRerenderOff()
    grab.Update()
    out = grab.GetOutput()
    scalars = out.GetPointData().GetScalars()
    bits = 8 * scalars.GetDataTypeSize()
    rgb = numpy_support.vtk_to_numpy(scalars).reshape(height, width, 3).astype(np.float64)
    if scalars.GetDataType() == vtk.VTK_UNSIGNED_CHAR:
        rgb /= 255.0
    return rgb[::-1], bits  # VTK's rows run bottom to top


def write_exr(path, rgb, attributes):
    """An uncompressed scanline EXR of float R, G, B (what `brickcast compare` reads)."""
    import numpy as np
    h, w, _ = rgb.shape

    def attr(name, kind, data):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(data)) + data

    channels = b"".join(c.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) for c in "BGR") + b"\0"
    box = struct.pack("<iiii", 0, 0, w - 1, h - 1)
    header = (struct.pack("<ii", 20000630, 2) + attr("channels", "chlist", channels) +
              attr("compression", "compression", b"\0") + attr("dataWindow", "box2i", box) +
              attr("displayWindow", "box2i", box) + attr("lineOrder", "lineOrder", b"\0") +
              attr("pixelAspectRatio", "float", struct.pack("<f", 1)) +
              attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0)) +
              attr("screenWindowWidth", "float", struct.pack("<f", 1)) +
              b"".join(attr(k, "string", v.encode()) for k, v in sorted(attributes.items())) + b"\0")
    line = 8 + 3 * 4 * w
    first = len(header) + 8 * h
    table = struct.pack("<%dQ" % h, *[first + y * line for y in range(h)])
    planes = rgb.astype("<f4")
    tmp = path + ".tmp-%d" % os.getpid()
    with open(tmp, "wb") as f:
        f.write(header + table)
        for y in range(h):
            f.write(struct.pack("<ii", y, 3 * 4 * w))
            for c in (2, 1, 0):  # B, G, R: channels in name order
                f.write(np.ascontiguousarray(planes[y, :, c]).tobytes())
    os.replace(tmp, path)


def read_exr_rgb(path):
    """R, G, B of a scanline EXR without compression or with ZIP/ZIPS (as brickcast writes
    them), top row first."""
    import numpy as np
    d = open(path, "rb").read()
    if struct.unpack_from("<i", d)[0] != 20000630:
        sys.exit("vtk_peer.py: %s: not an EXR" % path)
    p, attrs = 8, {}
    while d[p] != 0:
        name, kind, rest = d[p:].split(b"\0", 2)
        p += len(name) + len(kind) + 2
        n = struct.unpack_from("<i", d, p)[0]
        attrs[name.decode()] = d[p + 4:p + 4 + n]
        p += 4 + n
    p += 1
    names, c = [], attrs["channels"]
    while c[0] != 0:
        name, c = c.split(b"\0", 1)
        if struct.unpack_from("<i", c)[0] != 2:
            sys.exit("vtk_peer.py: %s: channel %s is not float" % (path, name.decode()))
        names.append(name.decode())
        c = c[16:]
    lines = {0: 1, 2: 1, 3: 16}.get(attrs["compression"][0])
    if lines is None:
        sys.exit("vtk_peer.py: %s: compression %d not read here" % (path, attrs["compression"][0]))
    x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"])
    w, h = x1 - x0 + 1, y1 - y0 + 1
    out = np.zeros((h, w, len(names)), np.float32)
    for o in struct.unpack_from("<%dQ" % ((h + lines - 1) // lines), d, p):
        y, size = struct.unpack_from("<ii", d, o)
        n = min(lines, y1 - y + 1)
        data = d[o + 8:o + 8 + size]
        if size < n * w * 4 * len(names):  # compressed: zlib, then undo the predictor and the split
            t = np.frombuffer(zlib.decompress(data), np.uint8).astype(np.int64)
            t[1:] -= 128
            t = np.cumsum(t) & 0xFF
            half = (len(t) + 1) // 2
            r = np.empty(len(t), np.uint8)
            r[0::2], r[1::2] = t[:half], t[half:]
            data = r.tobytes()
        out[y - y0:y - y0 + n] = np.frombuffer(data, "<f4").reshape(n, len(names), w).transpose(0, 2, 1)
    return np.stack([out[..., names.index(c)] for c in "RGB"], -1)


def compare(brickcast, image, reference):
    """`brickcast compare --json` of @p image against @p reference."""
    out = subprocess.run([brickcast, "compare", image, reference, "--json"], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)


def render(vtk, kind, scene, img, box, tf, step, runs, shading):
    """Renders with mapper @p kind: the seconds of each timed frame, the image and the GL strings."""
    w = scene.get("image", {}).get("width", 256)
    h = scene.get("image", {}).get("height", w)
    mapper = make_mapper(vtk, kind, step)
    mapper.SetInputData(img)
    mapper.SetClippingPlanes(box_planes(vtk, *box))
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(tf[0])
    prop.SetScalarOpacity(tf[1])
    prop.SetScalarOpacityUnitDistance(step)
    prop.SetInterpolationTypeToLinear()
    if shading:
        s = scene.get("shading", {})
        prop.ShadeOn()
        prop.SetAmbient(s.get("ambient", 0.3))
        prop.SetDiffuse(s.get("diffuse", 0.7))
        prop.SetSpecular(s.get("specular", 0.3))
        prop.SetSpecularPower(s.get("shininess", 32))
    else:
        prop.ShadeOff()
    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)
    ren = vtk.vtkRenderer()
    ren.SetBackground(*scene.get("background", [0, 0, 0]))
    ren.AddVolume(volume)
    set_camera(ren.GetActiveCamera(), scene.get("camera", {}))
    ren.ResetCameraClippingRange()
    window = vtk.vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetMultiSamples(0)
    window.SetSize(w, h)
    window.AddRenderer(ren)
    # The first frame uploads the volume and builds the tables (not timed); then each frame
    # is timed to its end (a one-pixel read waits for the GL pipeline).
    sync = vtk.vtkUnsignedCharArray()
    window.Render()
    window.GetRGBACharPixelData(0, 0, 0, 0, 0, sync)
    seconds = []
    for _ in range(runs):
        t0 = time.perf_counter()
        window.Render()
        window.GetRGBACharPixelData(0, 0, 0, 0, 0, sync)
        seconds.append(time.perf_counter() - t0)
    rgb, bits = read_back(vtk, window, w, h)
    caps = window.ReportCapabilities() or ""
    gl = {k: line.split(":", 1)[1].strip() for line in caps.splitlines()
          for k, tag in (("renderer", "OpenGL renderer string"), ("version", "OpenGL version string"))
          if line.startswith(tag)}
    if kind == "gpu" and not mapper.IsRenderSupported(window, prop):
        sys.exit("vtk_peer.py: vtkGPUVolumeRayCastMapper is not supported on " + gl.get("renderer", "this GL"))
    window.Finalize()
    return seconds, rgb, bits, gl


MAPPERS = {"fixed": "vtkFixedPointVolumeRayCastMapper", "gpu": "vtkGPUVolumeRayCastMapper"}


def main():
    ap = argparse.ArgumentParser(description="Render a brickcast scene with VTK's ray casters and time them.")
    ap.add_argument("scene")
    ap.add_argument("--mapper", choices=["fixed", "gpu", "both"], default="both")
    ap.add_argument("--runs", type=int, default=3, help="timed frames after the warm-up (default 3)")
    ap.add_argument("--step", type=float, help="sample distance, world units (default: the scene's step)")
    ap.add_argument("--shading", choices=["scene", "on", "off"], default="scene",
                    help="shading as the scene says (default), or forced on or off")
    ap.add_argument("--out", help="folder for the images (vtk_fixed.exr, vtk_gpu.exr); default: a temporary one")
    ap.add_argument("--reference", help="EXR to measure each image against with `brickcast compare` "
                    "(and the same image rounded to 8 bits, the floor of an 8-bit readback)")
    ap.add_argument("--brickcast", default=os.path.join(ROOT, "build", "bin", "brickcast"))
    ap.add_argument("--json", action="store_true", help="print a JSON summary")
    args = ap.parse_args()
    rerun_under_xvfb()
    try:
        import vtk
    except ImportError:
        sys.exit("vtk_peer.py: no VTK for /usr/bin/python3 (bash tools/setup.sh --peers installs python3-vtk9)")
    vtk.vtkObject.GlobalWarningDisplayOff()

    scene = json.load(open(args.scene))
    integ = scene.get("integrator", {})
    step = args.step or integ.get("step", 1 / 256)
    shading = {"scene": "shading" in scene.get("effects", []), "on": True, "off": False}[args.shading]
    if "iso-surface" in scene.get("effects", []):
        sys.exit("vtk_peer.py: the iso-surface effect has no VTK counterpart here")
    out = args.out or tempfile.mkdtemp(prefix="vtk_peer_images_")
    os.makedirs(out, exist_ok=True)
    work = tempfile.mkdtemp(prefix="vtk_peer_")
    try:
        t0 = time.perf_counter()
        voxels, spacing, what = volume_voxels(scene, os.path.dirname(os.path.abspath(args.scene)),
                                              args.brickcast, work)
        img, box_min, box_max, voxel = make_volume(vtk, voxels, spacing)
        load = time.perf_counter() - t0
        points = scene["transfer_function"]["points"]
        color, opacity, tf_notes = vtk_transfer_functions(vtk, points, step)
        if integ.get("method", "fixed") != "fixed" and not args.step:
            tf_notes.append("the scene's step doubling is rendered at a fixed step of its step")
        results = []
        floor = None
        if args.reference:
            import numpy as np
            ref = read_exr_rgb(args.reference)
            rounded = os.path.join(work, "reference_8bit.exr")
            write_exr(rounded, np.round(np.clip(ref, 0, 1) * 255) / 255, {})
            floor = compare(args.brickcast, rounded, args.reference)["eta_rel"]
        for kind in (["fixed", "gpu"] if args.mapper == "both" else [args.mapper]):
            box = (box_min, box_max)
            if kind == "gpu":  # VTK 9.1's GPU mapper clips half a voxel outside its planes
                box = ([m + v / 2 for m, v in zip(box_min, voxel)], [m - v / 2 for m, v in zip(box_max, voxel)])
            seconds, rgb, bits, gl = render(vtk, kind, scene, img, box, (color, opacity), step,
                                            args.runs, shading)
            path = os.path.join(out, "vtk_%s.exr" % kind)
            write_exr(path, rgb, {"brickcast:peer": MAPPERS[kind], "brickcast:scene": args.scene})
            notes = list(tf_notes)
            notes.append("readback %d-bit RGB" % bits)
            notes.append("early ray termination at remaining opacity < 255/32767 (fixed point)"
                         if kind == "fixed" else "early ray termination at opacity > 1 - 1/255")
            if kind == "fixed":
                notes.append("15-bit fixed-point opacities and colours; scalars mapped to %s table entries"
                             % ("32768" if voxels.dtype.kind == "f" else "one per integer value"))
            if kind == "gpu":
                notes.append("first sample one step after the ray enters the box, no jittering")
                notes.append("clipping planes half a voxel inside the box (VTK 9.1's GPU mapper clips "
                             "half a voxel outside them)")
            if shading:
                notes.append("shaded: VTK's Phong with its headlight is not brickcast's shading model; "
                             "times only")
            eta = compare(args.brickcast, path, args.reference) if args.reference else None
            results.append({
                "method": "vtk-" + kind, "mapper": MAPPERS[kind],
                "width": rgb.shape[1], "height": rgb.shape[0],
                "sample_distance": step, "opacity_unit_distance": step,
                "shading": shading, "models_agree": not shading and not tf_notes,
                "seconds": {"best": min(seconds), "min": min(seconds), "max": max(seconds), "runs": seconds},
                "eta_rel": eta["eta_rel"] if eta else None, "max_abs": eta["max_abs"] if eta else None,
                "image": path, "readback_bits": bits, "gl": gl, "notes": notes})
        summary = {"scene": args.scene, "volume": what, "dims": list(voxels.shape[::-1]),
                   "type": str(voxels.dtype), "seconds_load": load,
                   "reference": args.reference, "eta_rel_8bit_floor": floor,
                   "vtk": vtk.vtkVersion.GetVTKVersion(), "results": results}
        if args.json:
            print(json.dumps(summary, indent=2))
        else:
            for r in results:
                s = r["seconds"]
                print("%-34s %dx%d  step %.6g  %.3f s (%.3f-%.3f)  %s%s" % (
                    r["mapper"], r["width"], r["height"], step, s["best"], s["min"], s["max"], r["image"],
                    "  eta_rel %.3g" % r["eta_rel"] if r["eta_rel"] is not None else ""))
                for n in r["notes"]:
                    print("    " + n)
            if floor is not None:
                print("the reference rounded to 8 bits: eta_rel %.3g (the floor of an 8-bit readback)" % floor)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
