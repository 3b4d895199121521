# Manual check that a BVH written by manitrack opens in Blender's own importer as intended:
# imports FILE.bvh with Blender's BVH add-on (File > Import > Motion Capture defaults: Forward -Z,
# Up Y, native rotation modes; global_scale 10 for cm -> mm), then compares every joint's head,
# relative to the pelvis, with the joint positions of the CSV the BVH was made from (an estimate
# CSV, or a ground truth's positions.csv), on five frames. Blender is not a dependency of
# manitrack; install it to run this (apt-get install blender).
#   blender -b --python tests/report/blender_check.py -- out/main/estimate.bvh out/main/estimate.csv
# Prints one JSON line; exit 1 when a joint is off by more than 0.01 mm.
import builtins, csv, json, sys

import bpy
# Debian's Blender 3.4 importer opens with mode 'rU', which Python 3.11 refuses; strip the U.
_open = builtins.open
builtins.open = lambda f, mode='r', *a, **k: _open(f, mode.replace('U', ''), *a, **k)
argv = sys.argv[sys.argv.index('--') + 1:]
bvh, est = argv[0], argv[1]
for o in list(bpy.data.objects): bpy.data.objects.remove(o)
bpy.ops.import_anim.bvh(filepath=bvh, global_scale=10.0, frame_start=1, rotate_mode='NATIVE',
                        axis_forward='-Z', axis_up='Y', update_scene_fps=True, update_scene_duration=True)
arm = [o for o in bpy.data.objects if o.type == 'ARMATURE'][0]
scene = bpy.context.scene
rows = list(csv.reader(open(est)))
header = rows[0]
joints = [h[:-2] for h in header if h.endswith('.x') and not h.startswith('x.')]
worst = 0.0
frames = [0, 1, 100, 500, len(rows) - 2]
for f in frames:
    scene.frame_set(f + 1)
    bpy.context.view_layer.update()
    def head(name):
        p = arm.matrix_world @ arm.pose.bones[name].head
        return (p.x, p.z, -p.y)  # Blender Z-up back to the BVH's Y-up
    hips = head(joints[0])
    row = rows[f + 1]
    for j in joints:
        h = head(j)
        ours = [float(row[header.index(j + c)]) for c in ('.x', '.y', '.z')]
        d = max(abs(h[k] - hips[k] - ours[k]) for k in range(3))
        worst = max(worst, d)
print(json.dumps({"fps": scene.render.fps / scene.render.fps_base, "frame_end": scene.frame_end,
                  "hips_height_mm": hips[1], "joints": len(joints), "frames_checked": frames, "worst_mm": worst}))
sys.exit(0 if worst < 0.01 else 1)
