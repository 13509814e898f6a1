"""Solves per second inside Blender (headless bpy) on presets C and G, numba vs plain Python.

Usage::

    .venv/bin/python benchmarks/blender_speed.py              # both paths, C and G
    .venv/bin/python benchmarks/blender_speed.py --seconds 3  # shorter runs
    .venv/bin/python benchmarks/blender_speed.py --paths numba --bundled-numba
        # numba path from the --numba zip's own numba/llvmlite wheels (not the venv's)

For each path (numba-compiled kernels; ``NUMBA_DISABLE_JIT=1``, what Blender runs when
the zip carries no numba) a fresh Blender session builds and installs the extension zip,
builds an armature whose chain is the preset (one bone per joint, unit length along +Y,
the preset's axes as the bones' free IK axis, its limits as IK limits), keys a posture
and measures:

- ``solve``: the add-on's solver call alone (``Solver.solve`` on the mapped skeleton),
  each with a new random reachable target, warm-started like Live;
- ``live``: a whole Live update as the animator sees it: move the target, let Blender
  re-evaluate (``view_layer.update()``), the depsgraph handler reads the keyed pose from
  the action, solves, writes the pose bones;
- ``scrub``: Live stepping forward frame by frame (``scene.frame_set(f + 1)`` → the frame
  handler → the ``erik.sequence.Stepper`` steps: warm-started solve + the panel's motion
  filter → pose) on a target keyed once per frame along a smooth joint path;
- ``setup``: what every solve does before solving: read the chain's bones and look up the
  rig map and solver by every flag that matters (``engine.setup``, a cache hit);
- ``poll``: a button's ``poll()`` (``engine.setup_problem``).

Prints one line per (path, preset) with solves per second and the median time. Nothing
here is asserted: figures depend on the machine (see docs/blender.md for ours).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]


class _BundledOnly:
    """Import finder: numba and llvmlite only from the extension's own wheels."""

    def __init__(self, folder):
        self.folder = str(folder)

    def find_spec(self, name, path=None, target=None):
        if name in ("numba", "llvmlite"):
            import importlib.machinery

            spec = importlib.machinery.PathFinder.find_spec(name, [self.folder])
            if spec is None:
                raise ImportError(f"{name} is not bundled in the extension")
            return spec
        return None


def _child(zip_path: str, presets: list, seconds: float) -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in getattr(f, "__name__", type(f).__module__)]
    if os.environ.get("ERIK_BENCH_BUNDLED_NUMBA"):
        user = pathlib.Path(os.environ["BLENDER_USER_RESOURCES"])
        sys.meta_path.insert(0, _BundledOnly(user / "extensions" / ".local" / "lib" / "python3.11" / "site-packages"))
    import bpy
    import mathutils
    import numpy as np

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    import erik
    from erik import _jit

    mod = "bl_ext.user_default.erik_ik"
    live, rig, engine = (sys.modules[f"{mod}.{m}"] for m in ("live", "rig", "engine"))
    numba_file = getattr(_jit._numba, "__file__", None)
    out = {"jit": bool(_jit.JIT_ENABLED), "erik": erik.__file__, "numba": numba_file, "presets": {}}
    rng = np.random.default_rng(0)
    for name in presets:
        sk = erik.preset(name)
        scene = bpy.data.scenes.new(f"bench_{name}")
        bpy.context.window.scene = scene if bpy.context.window else None
        arm = bpy.data.objects.new(f"Rig{name}", bpy.data.armatures.new(f"Rig{name}"))
        scene.collection.objects.link(arm)
        bpy.context.view_layer.objects.active = arm
        bpy.ops.object.mode_set(mode="EDIT")
        prev = None
        for k, j in enumerate(sk.joints):
            b = arm.data.edit_bones.new(j.name)
            b.head, b.tail, b.roll = (0, k, 0), (0, k + 1, 0), 0.0
            if prev is not None:
                b.parent, b.use_connect = prev, True
            prev = b
        bpy.ops.object.mode_set(mode="OBJECT")
        axes = []
        for j in sk.joints:
            pb = arm.pose.bones[j.name]
            pb.rotation_mode = "QUATERNION"
            ax = "XYZ"[int(np.argmax(np.abs(j.axis)))]
            axes.append(ax)
            for a in "XYZ":
                setattr(pb, f"lock_ik_{a.lower()}", a != ax)
            setattr(pb, f"use_ik_limit_{ax.lower()}", True)
            setattr(pb, f"ik_min_{ax.lower()}", j.min_angle)
            setattr(pb, f"ik_max_{ax.lower()}", j.max_angle)
            pb.rotation_quaternion = mathutils.Quaternion(tuple(j.axis), rng.uniform(j.min_angle, j.max_angle) * 0.5)
            pb.keyframe_insert("rotation_quaternion", frame=1)
        target = bpy.data.objects.new(f"Target{name}", None)
        scene.collection.objects.link(target)
        target.rotation_mode = "QUATERNION"
        s = scene.erik_ik
        s.armature, s.root_bone, s.tip_bone, s.target = arm, sk.joints[0].name, sk.joints[-1].name, target
        s.solver = "erik"
        su = engine.setup(s)
        out["solver"] = su.solver.name
        arm_q = np.array([1.0, 0, 0, 0])
        targets = [
            su.rig_map.tip_world(rng.uniform(sk.lower, sk.upper), arm_q) for _ in range(4096)
        ]  # reachable targets
        depsgraph = bpy.context.evaluated_depsgraph_get()
        problem = engine.frame_problem(s, su, depsgraph, 1.0)
        t0 = time.perf_counter()
        first = su.solver.solve(su.rig_map.solver_target(targets[0], arm_q), problem.posture_rad)
        # warm-started calls (a read-only previous) are a second numba specialisation
        su.solver.solve(su.rig_map.solver_target(targets[1], arm_q), problem.posture_rad, first.angles)
        first_s = time.perf_counter() - t0
        times, conv, prev_sol = [], 0, first.angles
        deadline = time.perf_counter() + seconds
        i = 0
        while time.perf_counter() < deadline and i < len(targets):
            tau = su.rig_map.solver_target(targets[i], arm_q)
            t0 = time.perf_counter()
            r = su.solver.solve(tau, problem.posture_rad, prev_sol)
            times.append(time.perf_counter() - t0)
            conv += bool(r.converged)
            prev_sol = r.angles
            i += 1
        solve = {
            "n": len(times),
            "per_s": len(times) / sum(times),
            "median_ms": 1e3 * float(np.median(times)),
            "converged": conv / len(times),
            "first_calls_s": first_s,
        }
        # the chain read and checked before every solve (cache hit: docs/blender.md, "The chain is
        # checked on every solve") and a button's poll()
        checks = {}
        for what, fn in (("setup", engine.setup), ("poll", engine.setup_problem)):
            ct = []
            for _ in range(300):
                t0 = time.perf_counter()
                fn(s)
                ct.append(time.perf_counter() - t0)
            checks[what] = {"n": len(ct), "per_s": len(ct) / sum(ct), "median_ms": 1e3 * float(np.median(ct))}
        # whole Live updates through Blender
        with bpy.context.temp_override(scene=scene):
            s.live = True
            ltimes, solves0 = [], live.STATE.solves
            deadline = time.perf_counter() + seconds
            i = 0
            while time.perf_counter() < deadline and i < len(targets):
                t0 = time.perf_counter()
                target.rotation_quaternion = mathutils.Quaternion(tuple(targets[i]))
                bpy.context.view_layer.update()
                ltimes.append(time.perf_counter() - t0)
                i += 1
            done = live.STATE.solves - solves0
            s.live = False
        live_stats = {
            "n": len(ltimes),
            "per_s": len(ltimes) / sum(ltimes),
            "median_ms": 1e3 * float(np.median(ltimes)),
            "solved": done,
        }
        # Live scrubbed forward: the target keyed once per frame along a smooth joint path
        a0, a1 = rng.uniform(sk.lower, sk.upper) * 0.5, rng.uniform(sk.lower, sk.upper) * 0.5
        n_frames = 240
        for f in range(1, n_frames + 1):
            u = (f - 1) / (n_frames - 1)
            target.rotation_quaternion = mathutils.Quaternion(tuple(su.rig_map.tip_world(a0 + (a1 - a0) * u, arm_q)))
            target.keyframe_insert("rotation_quaternion", frame=f)
        with bpy.context.temp_override(scene=scene):
            scene.frame_set(1)
            s.live = True
            stimes, solves0 = [], live.STATE.solves
            deadline = time.perf_counter() + seconds
            f = 1
            while time.perf_counter() < deadline and f < n_frames:
                f += 1
                t0 = time.perf_counter()
                scene.frame_set(f)
                stimes.append(time.perf_counter() - t0)
            scrub_done = live.STATE.solves - solves0
            s.live = False
        scrub = {
            "n": len(stimes),
            "per_s": len(stimes) / sum(stimes),
            "median_ms": 1e3 * float(np.median(stimes)),
            "solved": scrub_done,
            "filter": s.filter_preset,
        }
        out["presets"][name] = {"solve": solve, "live": live_stats, "scrub": scrub, **checks}
    print("RESULT " + json.dumps(out))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", default="C,G")
    ap.add_argument("--seconds", type=float, default=5.0, help="time per measurement [s]")
    ap.add_argument("--paths", default="numba,python", help="numba, python or both")
    ap.add_argument("--core-ref", default="HEAD", help="git revision of the erik core to bundle ('' = working tree)")
    ap.add_argument(
        "--bundled-numba",
        action="store_true",
        help="numba path: install the --numba zip and import numba only from its wheels",
    )
    args = ap.parse_args(argv)
    sys.path.insert(0, str(REPO / "plugin"))
    import build as ext_build

    with tempfile.TemporaryDirectory(prefix="erik-blender-bench-") as tmp:
        zip_path = ext_build.build(tmp, log=lambda *_: None, core_ref=args.core_ref or None)
        numba_zip = None
        if args.bundled_numba:
            numba_zip = ext_build.build(
                pathlib.Path(tmp) / "numba", with_numba=True, log=lambda *_: None, core_ref=args.core_ref or None
            )
        core = f"core at {args.core_ref}" if args.core_ref else "core from the working tree"
        print(f"extension: {zip_path.name} ({core}); {args.seconds:g} s per measurement; Blender (bpy) headless")
        print(f"{'path':<7} {'preset':<6} {'measure':<6} {'per second':>11} {'median ms':>10} {'n':>6}  notes")
        for path in args.paths.split(","):
            env = dict(
                os.environ, BLENDER_USER_RESOURCES=str(pathlib.Path(tmp) / f"user_{path}"), NUMBA_NUM_THREADS="1"
            )
            use_zip = zip_path
            env.pop("ERIK_BENCH_BUNDLED_NUMBA", None)
            if path == "python":
                env["NUMBA_DISABLE_JIT"] = "1"
            else:
                env.pop("NUMBA_DISABLE_JIT", None)
                if numba_zip is not None:
                    use_zip = numba_zip
                    env["ERIK_BENCH_BUNDLED_NUMBA"] = "1"
            proc = subprocess.run(
                [sys.executable, __file__, "--child", str(use_zip), args.presets, str(args.seconds)],
                env=env,
                cwd=tmp,
                capture_output=True,
                text=True,
            )
            line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")), None)
            if line is None:
                print(f"{path}: Blender session failed:\n{proc.stderr[-3000:]}", file=sys.stderr)
                return 1
            res = json.loads(line[7:])
            label = "numba" if res["jit"] else "python"
            print(f"[{label}: solver {res['solver']}; {pathlib.Path(use_zip).name}; numba from {res['numba']}]")
            for name, r in res["presets"].items():
                s, lv = r["solve"], r["live"]
                print(
                    f"{label:<7} {name:<6} {'solve':<6} {s['per_s']:>11,.0f} {s['median_ms']:>10.3f} {s['n']:>6}  "
                    f"converged {100 * s['converged']:.0f}%, first two calls {s['first_calls_s']:.2f} s"
                )
                print(
                    f"{label:<7} {name:<6} {'live':<6} {lv['per_s']:>11,.0f} {lv['median_ms']:>10.3f} {lv['n']:>6}  "
                    f"{lv['solved']} Live solves (target move → depsgraph → solve → pose)"
                )
                sc = r["scrub"]
                print(
                    f"{label:<7} {name:<6} {'scrub':<6} {sc['per_s']:>11,.0f} {sc['median_ms']:>10.3f} {sc['n']:>6}  "
                    f"{sc['solved']} frame steps (frame change → Stepper.step, filter {sc['filter']} → pose)"
                )
                for what, note in (
                    ("setup", "chain read + checked against the cache key (every solve)"),
                    ("poll", "a button's poll(): the chain's checks, once per chain state"),
                ):
                    c = r.get(what)
                    if c:
                        print(
                            f"{label:<7} {name:<6} {what:<6} {c['per_s']:>11,.0f} {c['median_ms']:>10.3f} {c['n']:>6}  "
                            f"{note}"
                        )
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(sys.argv[2], sys.argv[3].split(","), float(sys.argv[4]))
    else:
        sys.exit(main())
