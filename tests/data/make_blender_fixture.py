"""Make configs/blender-camera.gltf (+ .bin) and blender-camera.json with Blender (bpy).

Run by hand (CI never needs Blender): `pip install bpy` in a Python 3.11 venv, then
`python tests/data/make_blender_fixture.py`. Blender writes the .gltf with its own exporter
(an independent writer), and the .json holds what Blender itself evaluates for the camera at
every frame (world location, metres, Blender's Z up; world rotation quaternion [x, y, z, w])
so tests/test_gltf.py can check the import against Blender's own numbers.

The scene: a camera parented to a static "Rig" empty (turned 30 degrees about Z, lifted 1 m,
scale 1), keyed at frames 1, 20, 48 and 72 at 24 fps with Bezier keys, and a focal-length
animation. Exported with "always sample animations" (the exporter bakes per frame).
"""

import json
import math
from pathlib import Path

import bpy

HERE = Path(__file__).resolve().parent
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = 24
scene.frame_start, scene.frame_end = 1, 72

rig = bpy.data.objects.new("Rig", None)
scene.collection.objects.link(rig)
rig.location = (0.5, -0.25, 1.0)
rig.rotation_euler = (0.0, 0.0, math.radians(30))

cam_data = bpy.data.cameras.new("CameraData")
cam_data.sensor_fit = "VERTICAL"
cam = bpy.data.objects.new("Camera", cam_data)
scene.collection.objects.link(cam)
cam.parent = rig
cam.rotation_mode = "XYZ"
keys = [
    (1, (0.0, -4.0, 0.6), (80, 0, 0), 35.0),
    (20, (1.0, -3.0, 0.8), (85, 0, 15), 40.0),
    (48, (2.0, -1.0, 1.2), (90, 5, 40), 50.0),
    (72, (2.5, 0.0, 1.3), (95, 0, 60), 50.0),
]
for frame, loc, rot, lens in keys:
    cam.location = loc
    cam.rotation_euler = tuple(math.radians(a) for a in rot)
    cam_data.lens = lens
    cam.keyframe_insert("location", frame=frame)
    cam.keyframe_insert("rotation_euler", frame=frame)
    cam_data.keyframe_insert("lens", frame=frame)
scene.camera = cam

frames = []
for f in range(1, 73):
    scene.frame_set(f)
    m = cam.matrix_world
    q = m.to_quaternion()
    frames.append(
        {
            "frame": f,
            "location": list(m.translation),
            "quat_xyzw": [q.x, q.y, q.z, q.w],
            "vfov_deg": math.degrees(cam_data.angle_y),
        }
    )
(HERE / "blender-camera.json").write_text(
    json.dumps({"fps": 24, "blender": bpy.app.version_string, "frames": frames}, indent=1) + "\n"
)
bpy.ops.export_scene.gltf(
    filepath=str(HERE.parent.parent / "configs" / "blender-camera.gltf"),
    export_format="GLTF_SEPARATE",
    export_cameras=True,
    export_yup=True,
    export_animations=True,
    export_force_sampling=True,
)
print("wrote configs/blender-camera.gltf and", HERE / "blender-camera.json")
