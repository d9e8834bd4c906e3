"""The "UMF" tab of the 3D viewport's sidebar (N panel)."""
import bpy

from . import jobs


class UMF_PT_generate(bpy.types.Panel):
    bl_idname = "UMF_PT_generate"
    bl_label = "Text to Motion"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "UMF"

    def draw(self, context):
        s = context.scene.umf
        layout = self.layout
        layout.prop(s, "prompt", text="")
        col = layout.column(align=True)
        col.prop(s, "agents")
        col.prop(s, "seconds")
        row = col.row(align=True)
        row.prop(s, "seed")
        row.operator("umf.randomize_seed", text="", icon="FILE_REFRESH")
        col.prop(s, "guidance")
        col.prop(s, "keep_apart")
        layout.prop(s, "quality")
        layout.prop(s, "target_rig")
        if s.target_rig is not None:
            row = layout.row(align=True)
            row.prop(s, "bone_map", text="")
            row.prop(s, "retarget_agent")
        row = layout.row(align=True)
        row.prop(s, "replace_previous")
        row.prop(s, "with_mesh")
        job = jobs.current
        if job is not None and not job.done.is_set():
            # Blender 3.4 has no progress widget in layouts: a percentage as text.
            layout.label(text=f"{job.stage}: {100 * job.fraction:.0f}%", icon="TIME")
            layout.operator("umf.cancel", icon="CANCEL")
        else:
            layout.operator("umf.generate", icon="PLAY")
            if s.status:
                layout.label(text=s.status)


class UMF_PT_output(bpy.types.Panel):
    bl_idname = "UMF_PT_output"
    bl_label = "Retarget and Export"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "UMF"
    bl_parent_id = "UMF_PT_generate"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = context.scene.umf
        layout = self.layout
        layout.operator("umf.retarget", icon="ARMATURE_DATA")
        layout.prop(s, "export_format", expand=True)
        op = layout.operator("umf.export", icon="EXPORT")
        op.format = s.export_format


classes = (UMF_PT_generate, UMF_PT_output)
