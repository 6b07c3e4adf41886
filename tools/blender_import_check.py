# Imports a .glb in Blender (headless) as an artist would and prints what arrived:
#   blender -b --factory-startup --python tools/blender_import_check.py -- FILE.glb
# Debian's Blender 3.4 needs import_shading="SMOOTH": its default path crashes on Debian's numpy.
import json
import sys

import bpy

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path, import_shading="SMOOTH")
meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
armatures = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
shape_keys = sum(len(o.data.shape_keys.key_blocks) if o.data.shape_keys else 0 for o in meshes)
print("ATU_BLENDER " + json.dumps({
    "meshes": len(meshes),
    "vertices": sum(len(o.data.vertices) for o in meshes),
    "shape_keys": shape_keys,
    "armatures": len(armatures),
    "bones": sum(len(a.data.bones) for a in armatures),
    "actions": len(bpy.data.actions),
    "frame_end": bpy.context.scene.frame_end,
}))
