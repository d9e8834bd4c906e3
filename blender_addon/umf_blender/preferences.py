"""Add-on preferences (Edit > Preferences > Add-ons > UMF): model, threads, backend."""
import bpy

ADDON_PACKAGE = __package__


class UMF_AP_preferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_PACKAGE

    model_path: bpy.props.StringProperty(name="Model", subtype="FILE_PATH", default="",
                                         description="Model file (.umf); empty: the bundled or default model")
    threads: bpy.props.IntProperty(name="Threads", default=0, min=0, max=256,
                                   description="CPU threads for generation (0: all cores)")
    backend: bpy.props.EnumProperty(name="Backend", default="AUTO", items=[
        ("AUTO", "Auto", "The compiled module, else the umf command line"),
        ("MODULE", "Module", "The compiled umf module, in Blender's process"),
        ("SUBPROCESS", "Subprocess", "The umf command line in a separate process"),
    ])
    cli_path: bpy.props.StringProperty(name="umf Program", subtype="FILE_PATH", default="",
                                       description="The umf command line for the subprocess backend (else $UMF_BIN or PATH)")

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "model_path")
        layout.prop(self, "threads")
        layout.prop(self, "backend")
        layout.prop(self, "cli_path")


class DefaultPreferences:
    """Used when the modules run without the add-on being enabled (batch scripts)."""
    model_path = ""
    threads = 0
    backend = "AUTO"
    cli_path = ""


def get(context=None):
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON_PACKAGE)
    return addon.preferences if addon is not None and addon.preferences is not None else DefaultPreferences()


classes = (UMF_AP_preferences,)
