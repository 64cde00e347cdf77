"""Procedural Cycles materials for the synthetic meal photos (foods, plate, table, cutlery).

All texture coordinates are object coordinates in metres, so every pattern
has a fixed physical size: the table's planks and checks are a size cue, and
a food's grain does not grow with the food.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..blender import import_bpy, nodes_on

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class FoodLook:
    """How one food looks: two colours mixed by a pattern of fixed physical scale.

    ``pattern_per_m`` is the pattern frequency in cycles per metre;
    ``edge_darkening`` darkens grazing surfaces (bread crust, cookie rims);
    ``bands_per_m`` > 0 adds horizontal layers (cake, sushi).
    """

    base: RGB
    accent: RGB
    pattern: str = "noise"  # noise | voronoi | wave
    pattern_per_m: float = 60.0
    roughness: float = 0.5
    bump: float = 0.1
    edge_darkening: float = 0.0
    edge_color: RGB = (0.2, 0.1, 0.04)
    bands_per_m: float = 0.0
    coat: float = 0.0  # clearcoat weight, shiny skins


# Linear-RGB colours picked by eye against photos of each food.
FOOD_LOOKS: dict[str, FoodLook] = {
    "apple": FoodLook((0.45, 0.03, 0.02), (0.5, 0.3, 0.04), "noise", 35.0, 0.35, 0.02, coat=0.4),
    "orange": FoodLook((0.85, 0.25, 0.01), (0.7, 0.18, 0.0), "voronoi", 900.0, 0.55, 0.25),
    "lemon": FoodLook((0.85, 0.65, 0.03), (0.7, 0.55, 0.02), "voronoi", 900.0, 0.5, 0.25),
    "egg": FoodLook((0.78, 0.55, 0.36), (0.7, 0.48, 0.3), "noise", 300.0, 0.6, 0.03),
    "banana": FoodLook((0.8, 0.6, 0.05), (0.35, 0.25, 0.03), "wave", 25.0, 0.5, 0.02),
    "bread_slice": FoodLook(
        (0.75, 0.6, 0.38), (0.6, 0.45, 0.25), "voronoi", 400.0, 0.85, 0.35, edge_darkening=0.8
    ),
    "cheese": FoodLook((0.85, 0.6, 0.12), (0.8, 0.55, 0.1), "noise", 80.0, 0.45, 0.05),
    "bagel": FoodLook(
        (0.55, 0.3, 0.1), (0.7, 0.5, 0.25), "noise", 120.0, 0.55, 0.15, edge_darkening=0.4, coat=0.2
    ),
    "muffin": FoodLook((0.4, 0.2, 0.07), (0.55, 0.33, 0.13), "voronoi", 200.0, 0.75, 0.4, edge_darkening=0.3),
    "cookie": FoodLook((0.6, 0.38, 0.15), (0.12, 0.05, 0.02), "voronoi", 150.0, 0.8, 0.3, edge_darkening=0.4),
    "sushi_roll": FoodLook(
        (0.85, 0.85, 0.8),
        (0.02, 0.04, 0.02),
        "voronoi",
        700.0,
        0.6,
        0.2,
        bands_per_m=0.0,
        edge_darkening=0.9,
        edge_color=(0.02, 0.04, 0.02),
    ),
    "cake_slice": FoodLook((0.8, 0.65, 0.45), (0.35, 0.12, 0.05), "noise", 150.0, 0.6, 0.1, bands_per_m=60.0),
    "potato": FoodLook((0.55, 0.38, 0.18), (0.4, 0.25, 0.1), "noise", 90.0, 0.8, 0.2),
    "rice_mound": FoodLook((0.85, 0.84, 0.8), (0.65, 0.64, 0.6), "voronoi", 700.0, 0.5, 0.5),
    # ECUSTFD's foods that the rows above lack (shapes: their generator in config/foods.csv).
    "pear": FoodLook((0.55, 0.55, 0.08), (0.45, 0.3, 0.05), "noise", 40.0, 0.45, 0.03, coat=0.2),
    "peach": FoodLook((0.75, 0.2, 0.06), (0.85, 0.5, 0.12), "noise", 25.0, 0.75, 0.02),
    "plum": FoodLook((0.22, 0.02, 0.07), (0.35, 0.06, 0.12), "noise", 40.0, 0.35, 0.02, coat=0.3),
    "kiwi": FoodLook((0.3, 0.19, 0.07), (0.2, 0.12, 0.04), "noise", 300.0, 0.9, 0.25),
    "mango": FoodLook((0.75, 0.42, 0.04), (0.3, 0.42, 0.05), "noise", 25.0, 0.4, 0.02, coat=0.2),
    "tomato": FoodLook((0.7, 0.04, 0.02), (0.6, 0.12, 0.02), "noise", 40.0, 0.25, 0.01, coat=0.6),
    "litchi": FoodLook((0.55, 0.08, 0.06), (0.4, 0.12, 0.05), "voronoi", 600.0, 0.7, 0.4),
    "doughnut": FoodLook(
        (0.6, 0.32, 0.09), (0.8, 0.6, 0.3), "noise", 100.0, 0.5, 0.1, edge_darkening=0.3, coat=0.3
    ),
    "bread": FoodLook((0.75, 0.6, 0.38), (0.6, 0.45, 0.25), "voronoi", 400.0, 0.85, 0.35, edge_darkening=0.8),
    "bun": FoodLook((0.88, 0.86, 0.8), (0.8, 0.78, 0.72), "noise", 150.0, 0.7, 0.05),
    "mooncake": FoodLook(
        (0.6, 0.33, 0.1), (0.45, 0.24, 0.06), "voronoi", 200.0, 0.6, 0.2, edge_darkening=0.3, coat=0.2
    ),
    "sachima": FoodLook((0.8, 0.58, 0.22), (0.65, 0.42, 0.12), "voronoi", 300.0, 0.6, 0.5),
    "grape": FoodLook((0.07, 0.008, 0.045), (0.16, 0.02, 0.09), "noise", 80.0, 0.25, 0.01, coat=0.5),
    "fried_dough_twist": FoodLook(
        (0.5, 0.23, 0.05), (0.7, 0.42, 0.12), "noise", 150.0, 0.45, 0.15, edge_darkening=0.35, coat=0.25
    ),
}
NEUTRAL_LOOK = FoodLook((0.6, 0.55, 0.5), (0.5, 0.45, 0.4), "noise", 100.0, 0.6, 0.05)

# Fixed physical table patterns (metres): a size cue in every photo.
PLANK_WIDTH_M = 0.12
PLANK_LENGTH_M = 0.9
PLANK_GAP_M = 0.003
CLOTH_CHECK_M = 0.03
TABLE_STYLES = ("wood", "cloth")


def food_look(category: str) -> FoodLook:
    """The look of ``category``; a neutral beige for unknown categories."""
    return FOOD_LOOKS.get(category, NEUTRAL_LOOK)


def _jitter(color: Sequence[float], rng: np.random.Generator, amount: float) -> tuple[float, ...]:
    scale = 1.0 + rng.uniform(-amount, amount)
    return tuple(float(np.clip(c * scale, 0.0, 1.0)) for c in color) + (1.0,)


class _Nodes:
    """Tiny builder for one material's node tree."""

    def __init__(self, name: str):
        bpy = import_bpy()
        self.material = bpy.data.materials.new(name)
        nodes_on(self.material)
        self.tree = self.material.node_tree
        self.bsdf = self.tree.nodes["Principled BSDF"]
        coords = self.tree.nodes.new("ShaderNodeTexCoord")
        self.object_coords = coords.outputs["Object"]

    def new(self, kind: str, **inputs):
        node = self.tree.nodes.new(kind)
        for key, value in inputs.items():
            node.inputs[key].default_value = value
        return node

    def link(self, output, input_socket) -> None:
        self.tree.links.new(output, input_socket)

    def mix_color(self, factor, a, b):
        """Linear mix of two colours (sockets or RGBA tuples) by ``factor`` socket."""
        mix = self.tree.nodes.new("ShaderNodeMix")
        mix.data_type = "RGBA"
        self.link(factor, mix.inputs["Factor"])
        for socket_name, value in (("A", a), ("B", b)):
            socket = _rgba_input(mix, socket_name)
            if isinstance(value, tuple):
                socket.default_value = value
            else:
                self.link(value, socket)
        return _rgba_output(mix)

    def pattern(self, kind: str, frequency_per_m: float):
        """A 0..1 pattern socket of fixed physical frequency."""
        if kind == "voronoi":
            node = self.new("ShaderNodeTexVoronoi", Scale=frequency_per_m)
            out = node.outputs["Distance"]
        elif kind == "wave":
            node = self.new("ShaderNodeTexWave", Scale=frequency_per_m, Distortion=6.0, Detail=2.0)
            node.bands_direction = "Z"
            out = node.outputs["Fac"]
        else:
            node = self.new("ShaderNodeTexNoise", Scale=frequency_per_m, Detail=3.0)
            out = node.outputs["Fac"]
        self.link(self.object_coords, node.inputs["Vector"])
        return out

    def bump(self, height, strength: float, distance_m: float = 0.002) -> None:
        if strength <= 0:
            return
        node = self.new("ShaderNodeBump", Strength=strength, Distance=distance_m)
        self.link(height, node.inputs["Height"])
        self.link(node.outputs["Normal"], self.bsdf.inputs["Normal"])


def _rgba_input(mix, name: str):
    # ShaderNodeMix has float, vector and colour sockets of the same name; pick the colour one.
    return next(s for s in mix.inputs if s.name == name and s.type == "RGBA")


def _rgba_output(mix):
    return next(s for s in mix.outputs if s.name == "Result" and s.type == "RGBA")


def food_material(category: str, rng: np.random.Generator):
    """A procedural material that looks like ``category`` (slight colour jitter from ``rng``)."""
    look = food_look(category)
    nodes = _Nodes(f"food_{category}")
    base = _jitter(look.base, rng, 0.08)
    accent = _jitter(look.accent, rng, 0.08)
    pattern = nodes.pattern(look.pattern, look.pattern_per_m)
    color = nodes.mix_color(pattern, base, accent)
    if look.bands_per_m > 0:
        bands = nodes.new("ShaderNodeTexWave", Scale=look.bands_per_m, Distortion=0.5)
        bands.bands_direction = "Z"
        nodes.link(nodes.object_coords, bands.inputs["Vector"])
        ramp = nodes.new("ShaderNodeMath", Value=0.5)
        ramp.operation = "GREATER_THAN"
        nodes.link(bands.outputs["Fac"], ramp.inputs[0])
        color = nodes.mix_color(ramp.outputs["Value"], color, _jitter(look.accent, rng, 0.05))
    if look.edge_darkening > 0:
        facing = nodes.new("ShaderNodeLayerWeight", Blend=0.35)
        edge = nodes.new("ShaderNodeMath", Value=look.edge_darkening)
        edge.operation = "MULTIPLY"
        edge.inputs[1].default_value = look.edge_darkening
        nodes.link(facing.outputs["Facing"], edge.inputs[0])
        color = nodes.mix_color(edge.outputs["Value"], color, (*look.edge_color, 1.0))
    nodes.link(color, nodes.bsdf.inputs["Base Color"])
    nodes.bsdf.inputs["Roughness"].default_value = look.roughness
    nodes.bsdf.inputs["Coat Weight"].default_value = look.coat
    nodes.bump(pattern, look.bump)
    return nodes.material


def scan_material(attribute: str, roughness: float = 0.6):
    """A scan's own colours (the colour ``attribute`` of its mesh: its texture or vertex colours) on
    a plain food BSDF, in place of the category's procedural look."""
    nodes = _Nodes("food_scan")
    colour = nodes.new("ShaderNodeVertexColor")
    colour.layer_name = attribute
    nodes.link(colour.outputs["Color"], nodes.bsdf.inputs["Base Color"])
    nodes.bsdf.inputs["Roughness"].default_value = roughness
    return nodes.material


def table_material(style: str, rng: np.random.Generator):
    """Wood planks (0.12 m wide) or a checked cloth (3 cm checks): fixed real size, random colour."""
    nodes = _Nodes(f"table_{style}")
    if style == "wood":
        tone = rng.uniform(0.6, 1.2)
        light = (0.45 * tone, 0.25 * tone, 0.11 * tone, 1.0)
        dark = (0.25 * tone, 0.12 * tone, 0.05 * tone, 1.0)
        # Brick texture sizes are in texture units; with Scale 1 and object coords they are metres.
        planks = nodes.new(
            "ShaderNodeTexBrick",
            Scale=1.0,
            **{"Mortar Size": PLANK_GAP_M, "Brick Width": PLANK_LENGTH_M, "Row Height": PLANK_WIDTH_M},
        )
        planks.offset = 0.37
        planks.inputs["Color1"].default_value = light
        planks.inputs["Color2"].default_value = (light[0] * 0.8, light[1] * 0.8, light[2] * 0.8, 1.0)
        planks.inputs["Mortar"].default_value = (0.03, 0.015, 0.01, 1.0)
        nodes.link(nodes.object_coords, planks.inputs["Vector"])
        grain = nodes.new("ShaderNodeTexWave", Scale=8.0, Distortion=8.0, Detail=3.0)
        grain.bands_direction = "Y"
        nodes.link(nodes.object_coords, grain.inputs["Vector"])
        color = nodes.mix_color(grain.outputs["Fac"], planks.outputs["Color"], dark)
        color = nodes.mix_color(planks.outputs["Fac"], color, (0.03, 0.015, 0.01, 1.0))
        nodes.link(color, nodes.bsdf.inputs["Base Color"])
        nodes.bsdf.inputs["Roughness"].default_value = 0.45
        nodes.bump(planks.outputs["Fac"], 0.3)
    else:
        hue = rng.choice(np.array([[0.5, 0.04, 0.03], [0.05, 0.12, 0.45], [0.06, 0.3, 0.08]]))
        checker = nodes.new("ShaderNodeTexChecker", Scale=1.0 / CLOTH_CHECK_M)
        checker.inputs["Color1"].default_value = (0.8, 0.8, 0.78, 1.0)
        checker.inputs["Color2"].default_value = (*[float(h) for h in hue], 1.0)
        offset = nodes.new("ShaderNodeVectorMath")
        offset.operation = "ADD"
        # Move off z=0, where floor() in the checker would flicker on the table plane.
        offset.inputs[1].default_value = (0.0, 0.0, CLOTH_CHECK_M / 2.0)
        nodes.link(nodes.object_coords, offset.inputs[0])
        nodes.link(offset.outputs["Vector"], checker.inputs["Vector"])
        weave = nodes.new("ShaderNodeTexNoise", Scale=1500.0, Detail=1.0)
        nodes.link(nodes.object_coords, weave.inputs["Vector"])
        nodes.link(checker.outputs["Color"], nodes.bsdf.inputs["Base Color"])
        nodes.bsdf.inputs["Roughness"].default_value = 0.9
        nodes.bump(weave.outputs["Fac"], 0.15)
    return nodes.material


def plate_material(rng: np.random.Generator):
    """Glazed ceramic, white to pale cream."""
    nodes = _Nodes("plate")
    tint = rng.uniform(0.0, 0.06)
    nodes.bsdf.inputs["Base Color"].default_value = (0.85, 0.85 - tint, 0.82 - 2 * tint, 1.0)
    nodes.bsdf.inputs["Roughness"].default_value = 0.15
    nodes.bsdf.inputs["Coat Weight"].default_value = 0.3
    return nodes.material


def metal_material():
    """Brushed stainless steel for cutlery."""
    nodes = _Nodes("steel")
    nodes.bsdf.inputs["Base Color"].default_value = (0.75, 0.75, 0.75, 1.0)
    nodes.bsdf.inputs["Metallic"].default_value = 1.0
    nodes.bsdf.inputs["Roughness"].default_value = 0.25
    return nodes.material


@dataclass(frozen=True)
class CardLook:
    """How one bank card looks: a saturated base colour, a second colour as a gradient along
    its long side or as a stripe across it, and maybe a gold chip."""

    base: RGB
    accent: RGB
    style: str  # gradient | stripe
    stripe_at: float  # the stripe's centre, as a share of the short side from the card's middle
    chip: bool
    roughness: float


def card_look(rng: np.random.Generator) -> CardLook:
    """A random card look: hue anywhere, high saturation, mid to high value (linear RGB)."""
    def colour() -> RGB:
        hue, value = rng.uniform(0.0, 1.0), rng.uniform(0.25, 0.9)
        rgb = np.clip(np.abs(np.mod(hue * 6.0 + np.array([0.0, 4.0, 2.0]), 6.0) - 3.0) - 1.0, 0.0, 1.0)
        rgb = value * (1.0 - rng.uniform(0.6, 0.95) * (1.0 - rgb))
        return tuple(float(c) ** 2.2 for c in rgb)

    return CardLook(
        base=colour(),
        accent=colour(),
        style=str(rng.choice(["gradient", "stripe"])),
        stripe_at=float(rng.uniform(-0.3, 0.3)),
        chip=bool(rng.random() < 0.7),
        roughness=float(rng.uniform(0.2, 0.5)),
    )


def _math(nodes: _Nodes, operation: str, a, b: float):
    """A Math node ``a (op) b`` of a socket and a constant; returns its output socket."""
    node = nodes.new("ShaderNodeMath")
    node.operation = operation
    nodes.link(a, node.inputs[0])
    node.inputs[1].default_value = b
    return node.outputs["Value"]


def card_material(look: CardLook, length_m: float, width_m: float):
    """A card's plastic, its patterns laid out in the card's own frame (object coordinates,
    long side on x, metres)."""
    nodes = _Nodes("card")
    xyz = nodes.new("ShaderNodeSeparateXYZ")
    nodes.link(nodes.object_coords, xyz.inputs[0])
    x, y = xyz.outputs["X"], xyz.outputs["Y"]
    width = width_m
    if look.style == "gradient":
        factor = _math(nodes, "ADD", _math(nodes, "DIVIDE", x, length_m), 0.5)
    else:  # a band a fifth of the short side wide
        offset = _math(nodes, "ABSOLUTE", _math(nodes, "SUBTRACT", y, look.stripe_at * width), 0.0)
        factor = _math(nodes, "LESS_THAN", offset, 0.1 * width)
    color = nodes.mix_color(factor, (*look.base, 1.0), (*look.accent, 1.0))
    if look.chip:  # ISO 7816's contact plate: about 11 x 9 mm, left of the middle
        in_x = _math(nodes, "LESS_THAN", _math(nodes, "ABSOLUTE", _math(nodes, "ADD", x, 0.3 * length_m), 0.0), 0.0055)
        in_y = _math(nodes, "LESS_THAN", _math(nodes, "ABSOLUTE", _math(nodes, "SUBTRACT", y, 0.05 * width), 0.0), 0.0045)
        chip = nodes.new("ShaderNodeMath")
        chip.operation = "MULTIPLY"
        nodes.link(in_x, chip.inputs[0])
        nodes.link(in_y, chip.inputs[1])
        color = nodes.mix_color(chip.outputs["Value"], color, (0.75, 0.55, 0.2, 1.0))
    nodes.link(color, nodes.bsdf.inputs["Base Color"])
    nodes.bsdf.inputs["Roughness"].default_value = look.roughness
    nodes.bsdf.inputs["Coat Weight"].default_value = 0.3
    return nodes.material
