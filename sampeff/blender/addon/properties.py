"""The panel's settings (per scene) and the heatmap legend (per object)."""

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

__all__ = ["SampeffLegendRow", "SampeffSettings", "register", "settings", "unregister"]

#: the objectives of sampeff.optimize (the score each one cuts)
OBJECTIVES = (
    ("p99", "p99", "Equal 99th-percentile Γ on every chart: cuts M_p99 (robust to slivers)"),
    ("inf", "inf", "Equal worst Γ on every chart: cuts M_inf (the paper's matched charts)"),
    ("2", "2", "The L² optimum: cuts M_2"),
)


class SampeffSettings(bpy.types.PropertyGroup):
    apply_modifiers: BoolProperty(
        name="Apply Modifiers", default=True,
        description="Score the mesh with its modifiers applied (the evaluated mesh), as an "
        "export would; the face attributes are written only when the modifiers keep the faces",
    )  # fmt: skip
    texture_size_from: EnumProperty(
        name="Texture Size",
        items=(
            ("IMAGES", "Images", "Each material's image size (1024x1024 where unknown)"),
            ("CUSTOM", "Custom", "The same size for every texture"),
        ),
        default="IMAGES",
    )
    texture_width: IntProperty(name="Width", default=1024, min=1, max=2**31 - 1, soft_max=16384)
    texture_height: IntProperty(name="Height", default=1024, min=1, max=2**31 - 1,
                                soft_max=16384)  # fmt: skip
    density: FloatProperty(
        name="Target Density", default=1024.0, min=1e-9, soft_min=1.0, soft_max=16384.0,
        precision=2,
        description="Texel density to reach (texels per world unit): gives the texture size "
        "needed for it everywhere (from M_inf) and on 99% of the surface (from M_p99)",
    )  # fmt: skip
    pow2: BoolProperty(
        name="Powers of Two",
        default=True,
        description="Round the required texture sizes up to powers of two",
    )
    heatmap_metric: EnumProperty(
        name="Show",
        items=(
            ("density", "Density", "Texel density 1/Γ (texels per world unit)"),
            ("isotropy", "Isotropy", "λ2/λ1: 1 = square texels on the surface"),
            ("fold", "Fold-overs", "Fold-overs against normal and mirrored charts"),
        ),
        default="density",
    )
    worst: EnumProperty(
        name="Worst Faces",
        items=(
            ("P01", "Below density_p01",
             "The faces below the density 99% of the surface meets: the worst 1% of it"),
            ("COUNT", "Count", "The given number of faces of largest Γ"),
        ),
        default="P01",
    )  # fmt: skip
    worst_count: IntProperty(name="Count", default=10, min=1)
    objective: EnumProperty(name="Objective", items=OBJECTIVES, default="p99")
    keep_shape: BoolProperty(
        name="Keep Shape", default=False,
        description="Only rotate and scale the charts (painted textures keep their aspect)",
    )  # fmt: skip

    def as_settings(self):
        """The :class:`~.scoring.Settings` of a scoring run."""
        from .scoring import Settings

        size = None
        if self.texture_size_from == "CUSTOM":
            size = (self.texture_width, self.texture_height)
        return Settings(self.apply_modifiers, size, float(self.density), bool(self.pow2))


class SampeffLegendRow(bpy.types.PropertyGroup):
    color: FloatVectorProperty(name="Colour", subtype="COLOR_GAMMA", size=3, min=0.0, max=1.0)
    text: StringProperty(name="Value")


_CLASSES = (SampeffSettings, SampeffLegendRow)


def settings(context) -> SampeffSettings:
    return context.scene.sampeff


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.sampeff = PointerProperty(type=SampeffSettings)
    bpy.types.Object.sampeff_legend = CollectionProperty(type=SampeffLegendRow)
    bpy.types.Object.sampeff_legend_title = StringProperty(name="Heatmap")


def unregister():
    del bpy.types.Object.sampeff_legend_title
    del bpy.types.Object.sampeff_legend
    del bpy.types.Scene.sampeff
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
