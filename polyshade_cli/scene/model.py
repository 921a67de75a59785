"""The scene model: meshes with transforms and Phong materials, one camera, lights.

Everything a render needs and nothing more: no scene graph, no plug-ins. Colours are linear
RGB: surface colours in [0, 1], light and ambient intensities >= 0 (they may exceed 1). All
positions and directions are in world space. The shading methods are the names registered in
``shading.METHODS``; the settings' ranges and defaults are declared in ``scene.schema`` (the
numeric limits in ``limits``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from polyshade_cli.io.meshdata import MeshData

Vec3 = tuple[float, float, float]

SPECULAR_MODELS = ("blinn", "phong")
UP_AXES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
LIGHT_TYPES = ("directional", "point")
FAST_PHONG_EVALUATIONS = ("direct", "forward-difference")
DATA_CHANNELS = ("depth", "normal", "position", "id", "method")  # --aov: an EXR's channels
VIEW_NAME = r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}"  # a view's name: part of a file name


@dataclass(frozen=True)
class Material:
    """Phong material of one object.

    ``color`` is the diffuse colour Od (per-vertex colours multiply it), ``specular_color`` Os;
    ``ka``, ``kd``, ``ks`` weight the ambient, diffuse and specular terms; ``ns`` is the
    specular exponent.
    """

    color: Vec3 = (0.8, 0.8, 0.8)
    ka: float = 1.0
    kd: float = 0.9
    ks: float = 0.3
    ns: float = 40.0
    specular_color: Vec3 = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Light:
    """A directional light (``vector`` points from the surface towards the light) or a point
    light (``vector`` is its position), with colour Il and, for point lights, the attenuation
    f_att = min(1, 1 / (a0 + a1 d + a2 d^2))."""

    type: str  # "directional" | "point"
    vector: Vec3
    color: Vec3 = (1.0, 1.0, 1.0)
    attenuation: Vec3 = (1.0, 0.0, 0.0)


@dataclass(frozen=True)
class CameraSettings:
    """The camera as the user gives it (f3d's option names); ``camera.build_camera`` turns it,
    with the scene's bounds, into a concrete ``camera.Camera``. ``None`` means "frame the
    scene automatically"."""

    position: Vec3 | None = None
    focal_point: Vec3 | None = None
    view_up: Vec3 | None = None
    view_angle: float = 30.0
    orthographic: bool = False
    azimuth: float = 0.0
    elevation: float = 0.0
    up: str = "+Y"
    direction: Vec3 | None = None  # look along it, framing the scene (no position given)
    zoom: float = 1.0  # the field of view (or orthographic height) divided by it


@dataclass(frozen=True)
class View:
    """A named camera of a scene file (``[[view]]``): the scene's ``[camera]`` with the keys
    the view gives replaced."""

    name: str
    camera: CameraSettings


@dataclass(frozen=True)
class SceneObject:
    """One mesh (a file, or a ``MeshData`` in memory) placed in the world: scale, then
    rotate (degrees about X, then Y, then Z, fixed axes), then translate."""

    mesh: Path | MeshData  # a file, or a mesh in memory (``io.meshdata``)
    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    material: Material = field(default_factory=Material)
    shading: str | None = None  # None: the scene's [render] shading
    crease_angle: float | None = None  # None: the scene's [render] crease_angle
    # the Material fields the scene file or the command line gave, which a mesh file's own
    # materials (MTL Ka, Ks, Ns) do not replace
    material_given: frozenset[str] = frozenset()


@dataclass(frozen=True)
class RenderSettings:
    """Image and method settings that apply to the whole scene."""

    width: int = 1024
    height: int = 768
    shading: str = "phong"
    background: Vec3 = (0.0, 0.0, 0.0)
    transparent: bool = False  # --no-background: alpha 0 where nothing is drawn
    specular_model: str = "blinn"
    perspective_correct: bool = False
    backface_culling: bool = False
    crease_angle: float = 60.0
    recompute_normals: bool = False
    fast_phong_tolerance: float = 1.0 / 255.0  # fast-phong: error above which exact Phong is used
    fast_phong_eval: str = "direct"  # fast-phong: "direct" or "forward-difference"
    tolerance: float | None = None  # auto (and fast-phong): the error allowed, in 8-bit levels
    threads: int = 1  # rasterization threads (the CLI's default as well)
    drop_invalid: bool = False  # drop faces using non-finite/huge vertices instead of refusing
    samples: int = 1  # anti-aliasing: samples x samples samples a pixel, box-filtered
    aov: tuple[str, ...] = ()  # data channels of an EXR beside colour and depth (DATA_CHANNELS)


@dataclass(frozen=True)
class Scene:
    """A whole scene. ``lights`` empty means the default key light; ``ambient`` None means the
    default dim ambient term."""

    objects: tuple[SceneObject, ...]
    render: RenderSettings = field(default_factory=RenderSettings)
    camera: CameraSettings = field(default_factory=CameraSettings)
    lights: tuple[Light, ...] = ()
    ambient: Vec3 | None = None
    source: Path | None = None  # the scene file, or None for a bare mesh
    views: tuple[View, ...] = ()  # the scene file's named views ([[view]])


DEFAULT_AMBIENT: Vec3 = (0.1, 0.1, 0.1)
