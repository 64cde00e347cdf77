"""Benchmark the Blender renders: rig views against a bare bpy loop, and meal photos.

Run: python benchmarks/bench_render.py   (about a minute on 2 CPU cores)
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from realscale import blender  # noqa: E402
from realscale.render import RenderSettings, camera_position, camera_rig, render_views  # noqa: E402
from realscale.seeding import rng_for  # noqa: E402
from realscale.synthfood.photo import PhotoSettings, render_item_photos, sample_frame_specs  # noqa: E402

N_VIEWS = 9
PHOTO_FRAMES = 4


def canonical_meshes() -> dict[str, trimesh.Trimesh]:
    """Three shapes normalized to a unit bounding sphere at the origin."""
    shapes = {
        "sphere": trimesh.creation.icosphere(subdivisions=4),
        "box": trimesh.creation.box(extents=(1.0, 0.6, 0.3)),
        "torus": trimesh.creation.torus(major_radius=0.7, minor_radius=0.25),
    }
    for mesh in shapes.values():
        mesh.apply_translation(-mesh.bounding_sphere.primitive.center)
        mesh.apply_scale(1.0 / mesh.bounding_sphere.primitive.radius)
    return shapes


def bare_loop_seconds_per_view(mesh: trimesh.Trimesh, settings: RenderSettings, scratch: Path) -> float:
    """The same views rendered by a minimal hand-written bpy loop (the floor we compare against)."""
    import bpy

    started = time.perf_counter()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = settings.samples
    scene.cycles.use_denoising = False
    scene.render.resolution_x = scene.render.resolution_y = settings.resolution
    scene.render.film_transparent = True
    scene.render.threads_mode = "FIXED"
    scene.render.threads = settings.threads
    data = bpy.data.meshes.new("m")
    data.from_pydata(mesh.vertices.tolist(), [], mesh.faces.tolist())
    obj = bpy.data.objects.new("m", data)
    scene.collection.objects.link(obj)
    camera = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    camera.data.lens, camera.data.sensor_width = settings.focal_mm, settings.sensor_mm
    scene.collection.objects.link(camera)
    scene.camera = camera
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    scene.collection.objects.link(sun)
    views = camera_rig(settings.elevations_deg, settings.n_views)
    for view in views:
        blender.look_at(camera, camera_position(view, settings.camera_distance), (0, 0, 0))
        scene.render.filepath = str(scratch / f"bare_{view.index}.png")
        with blender.quiet_stdout():
            bpy.ops.render.render(write_still=True)
    return (time.perf_counter() - started) / len(views)


def rig_seconds_per_view(mesh: trimesh.Trimesh, settings: RenderSettings, out_dir: Path) -> float:
    started = time.perf_counter()
    render_views(mesh.vertices, mesh.faces, out_dir, settings, log=lambda _: None)
    return (time.perf_counter() - started) / settings.n_views


def main() -> None:
    import bpy  # noqa: F401  (import time is not part of any figure)

    settings = RenderSettings(n_views=N_VIEWS, contact_sheet=False)
    sweep = replace(settings, n_views=6)
    meshes = canonical_meshes()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rig_times, bare_times = [], []
        for name, mesh in meshes.items():
            bare_times.append(bare_loop_seconds_per_view(mesh, settings, tmp))
            rig_times.append(rig_seconds_per_view(mesh, settings, tmp / f"rig_{name}"))
        rig, bare = statistics.median(rig_times), statistics.median(bare_times)
        rows.append((f"render_views s/view @224 (median of 3 meshes, {N_VIEWS} views)", f"{rig:.3f}"))
        rows.append(("bare bpy loop s/view @224", f"{bare:.3f}"))
        rows.append(("ratio render_views / bare (target <= 1.15)", f"{rig / bare:.2f}"))
        for resolution in (128, 224, 336):
            seconds = rig_seconds_per_view(meshes["sphere"], replace(sweep, resolution=resolution), tmp / f"res{resolution}")
            rows.append((f"render_views views/s @{resolution}", f"{1.0 / seconds:.1f}"))

        photo_settings = PhotoSettings()
        apple = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
        apple.apply_translation((0.0, 0.0, 0.04))
        frames = sample_frame_specs(rng_for("bench"), [f"f{i}" for i in range(PHOTO_FRAMES)], photo_settings)
        paths = [[tmp / f"{kind}_{f.frame_id}.png" for f in frames] for kind in ("photo", "mask", "plate")]
        started = time.perf_counter()
        records = render_item_photos(apple.vertices, apple.faces, "apple", frames, *paths, photo_settings, log=lambda _: None)
        total = time.perf_counter() - started
        per_frame = statistics.median(r["seconds"] for r in records)
        rows.append((f"scene photo s/photo @{photo_settings.resolution} (median of {PHOTO_FRAMES})", f"{per_frame:.2f}"))
        rows.append(("scene photo s/photo incl. scene set-up", f"{total / PHOTO_FRAMES:.2f}"))

    width = max(len(label) for label, _ in rows)
    print(f"{'figure':<{width}}  value")
    for label, value in rows:
        print(f"{label:<{width}}  {value}")


if __name__ == "__main__":
    main()
