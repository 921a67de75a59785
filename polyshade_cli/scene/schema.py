"""The settings schema: every render setting declared once.

A ``Setting`` gives a setting's name, its kind of value (type with its range or choices), its
default, where it lives in a scene file (section and key) and on the command line (flag), its
help text, and the settings it conflicts with. From this one table

- ``scene.values`` reads each kind's values as the command line spells them (``parse_text``),
- ``cli.params`` makes the ``polyshade render`` options (click parameter types wrapping
  ``values``, and ranges),
- ``scene.sections`` reads and validates the scene file's ``[render]``, ``[camera]``,
  ``[ambient]`` and ``material`` tables,
- ``apply_overrides`` applies the options given on the command line to a scene,
- ``check_combinations`` refuses settings that contradict each other.

Settings that only apply with some shading methods are the methods' own options
(``shading.registry.ShadingMethod.options``); given on the command line while no object uses
such a method they are reported as ignored (a warning, not an error: a scene file may keep
them for a later ``--shading``).

Kinds say what a value is, not how a syntax spells it: the command line reads ``1,0,0`` where
a scene file has ``[1, 0, 0]``, each with its own wording of the same range.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

from polyshade_cli.errors import InputError
from polyshade_cli.limits import (
    JPEG_QUALITY,
    MAX_COORDINATE,
    MAX_EXPONENT,
    MAX_INTENSITY,
    MAX_RESOLUTION,
    MAX_SAMPLES,
    MAX_THREADS,
    MAX_TURNTABLE,
    PNG_COMPRESSION,
    VIEW_ANGLE_RANGE,
    ZOOM_RANGE,
)
from polyshade_cli.scene.model import (
    DATA_CHANNELS,
    DEFAULT_AMBIENT,
    FAST_PHONG_EVALUATIONS,
    SPECULAR_MODELS,
    UP_AXES,
    CameraSettings,
    Material,
    RenderSettings,
    Scene,
)

# --- kinds of values ---------------------------------------------------------------------------
# Named tuples rather than dataclasses: they are made at every start of the command line, and a
# frozen dataclass costs several times as much to create.


class Number(NamedTuple):
    """A number in [``lo``, ``hi``]; ``inf`` is also accepted on the command line if
    ``cli_inf`` (scene files accept finite numbers only)."""

    lo: float = -math.inf
    hi: float = math.inf
    cli_inf: bool = False

    @property
    def text(self) -> str:
        """The accepted numbers, as messages and the docs describe them."""
        if math.isinf(self.lo) and math.isinf(self.hi):
            return "a finite number"
        if math.isinf(self.hi):
            return f"a number >= {self.lo:g}"
        return f"a number in [{self.lo:g}, {self.hi:g}]"

    def accepts(self, x: float) -> bool:
        """Whether the finite number ``x`` is in range."""
        return self.lo <= x <= self.hi


class Integer(NamedTuple):
    """An integer in [``lo``, ``hi``] (``hi`` None: no upper bound)."""

    lo: int
    hi: int | None = None

    @property
    def text(self) -> str:
        """The accepted integers, as messages and the docs describe them."""
        if self.hi is None:
            return f"an integer >= {self.lo}"
        return f"an integer in [{self.lo}, {self.hi}]"


class Vector(NamedTuple):
    """Three numbers, each in ``component``'s range, not all zero if ``nonzero``; ``what``
    names the components on the command line (``X,Y,Z`` or ``R,G,B``)."""

    component: Number
    nonzero: bool = False
    what: str = "X,Y,Z"


class Resolution(NamedTuple):
    """``[width, height]``: two integers in [1, ``MAX_RESOLUTION``]."""

    largest: int = MAX_RESOLUTION


class Choice(NamedTuple):
    """One of ``options``. The command line compares case-insensitively; scene files exactly,
    except an axis (``signs``): its letter in either case, its ``+`` left out or not (``y``
    and ``Y`` for ``+Y``), as on the command line."""

    options: tuple[str, ...]
    signs: bool = False

    def normalize(self, text: str) -> str:
        """``text`` as it is compared with the options."""
        if not self.signs:
            return text
        text = text.upper()
        return text if text.startswith(("+", "-")) else "+" + text


class Method(NamedTuple):
    """The name of a registered shading method (the choices are ``shading.METHODS``, which
    the reader and the command line are given). The command line takes comma-separated
    lists of them, ``all`` for every method, and collects repeated options."""


class ChannelList(NamedTuple):
    """Comma-separated names of an EXR's data channels (``model.DATA_CHANNELS``; ``all``
    for every one)."""

    options: tuple[str, ...] = DATA_CHANNELS


class ViewName(NamedTuple):
    """The name of one of a scene file's views (``[[view]]``; ``model.VIEW_NAME``)."""


class OutputFile(NamedTuple):
    """A file the command line writes besides its images (``--depfile``,
    ``--contact-sheet``)."""


class Flag(NamedTuple):
    """A boolean: a flag on the command line, ``true``/``false`` in a scene file."""


class LightSpec(NamedTuple):
    """``TYPE:X,Y,Z[:R,G,B]`` lights on the command line (``[[light]]`` tables in a scene
    file, read by ``scene.sections``)."""


class MaterialTerms(NamedTuple):
    """``ka=..,kd=..,ks=..,ns=..`` on the command line: the ``MATERIAL_TERMS`` settings."""


Kind = (Number | Integer | Vector | Resolution | Choice | Method | ChannelList | ViewName
        | OutputFile | Flag | LightSpec | MaterialTerms)

COORDINATE = Number(-MAX_COORDINATE, MAX_COORDINATE)
INTENSITY = Number(0.0, MAX_INTENSITY)
UNIT = Number(0.0, 1.0)
ANGLE = Number(0, 180)  # integers: the messages say [0, 180] and 0<=x<=180
POSITION = Vector(COORDINATE)
DIRECTION = Vector(COORDINATE, nonzero=True)
COLOR = Vector(UNIT, what="R,G,B")
INTENSITY_COLOR = Vector(INTENSITY, what="R,G,B")

# --- settings ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Setting:
    """One setting.

    Attributes
    ----------
    name : the option's parameter name (``--camera-position`` gives ``camera_position``).
    section : what it sets: ``render`` (``RenderSettings``), ``camera`` (``CameraSettings``),
        ``material`` (every object's ``Material``), ``ambient`` and ``lights`` (the scene's),
        ``batch`` (which images a run makes: turntable, views) or ``run`` (the command
        line's own: threads, reports, limits); also the scene file's table that holds it.
    field : the attribute it sets (``RenderSettings.transparent`` for ``no_background``);
        ``resolution`` sets ``width`` and ``height``.
    kind : the kind of value.
    help : the help text (``help_text`` adds the default).
    toml : its key in the scene file's ``[section]`` table (an object's ``material`` table
        for material settings), or None if the command line alone has it.
    flag : its command-line option, or None if scene files alone have it.
    default : the command line's own default, for ``run`` settings (the others default to
        the scene's value, else the model's: ``model_default``).
    conflicts : names of settings that contradict it when given together.
    overrides_objects : the ``SceneObject`` field that the command line's value replaces in
        every object too (``shading``, ``crease_angle``).
    short_flag : a one-letter alias of ``flag``.
    multiple : the option may be repeated (its values are collected).
    implies : other fields of its section that the command line's value sets too
        (``--background`` makes the background opaque, even where the file has
        ``no_background = true``).
    shown_default : how help texts show the default, where it is not the model's value
        written out (``1/255``, ``the available cores``).
    """

    name: str
    section: str
    field: str
    kind: Kind
    help: str
    toml: str | None = None
    flag: str | None = None
    default: Any = None
    conflicts: tuple[str, ...] = ()
    overrides_objects: str | None = None
    short_flag: str | None = None
    multiple: bool = False
    implies: tuple[tuple[str, Any], ...] = ()
    shown_default: str | None = None


MAX_SAMPLES_DEFAULT = 8192 * 8192 * 4
"""The default ``--max-samples``: the largest image ``--max-pixels`` allows, at 2 x 2 samples.
At this bound, 4096 x 4096 at ``--samples 4``, the bunny renders in 15 s on a 2-core machine
(docs/usage.md); ``--samples 16`` there (4.3 G samples) would run for minutes. A smaller bound would
refuse renders that work today; a larger one would let such typos run on, unbounded in
practice: the banded sampling keeps the memory low, so no memory guard stops them."""


SETTINGS: tuple[Setting, ...] = (
    Setting("shading", "render", "shading", Method(),
            "Shading method, or a comma-separated list of methods (all: every method), one "
            "image each from one rasterization; repeatable, the lists add up.",
            toml="shading", flag="--shading", overrides_objects="shading", multiple=True),
    Setting("resolution", "render", "resolution", Resolution(),
            "Image size in pixels.", toml="resolution", flag="--resolution"),
    Setting("samples", "render", "samples", Integer(1, MAX_SAMPLES),
            "Anti-aliasing: N x N samples a pixel on an ordered grid, averaged in linear "
            "light (1: one at the pixel centre, no anti-aliasing).", toml="samples",
            flag="--samples"),
    Setting("background", "render", "background", COLOR,
            "Background colour, linear RGB in [0, 1].", toml="background",
            flag="--background", conflicts=("no_background",),
            implies=(("transparent", False),)),
    Setting("aov", "render", "aov", ChannelList(),
            "EXR data channels beside R, G, B, A and Z: depth (Z), normal (N.X, N.Y, N.Z), "
            "position (P.X, P.Y, P.Z), id (id.object, id.triangle), method; comma-separated, "
            "all for every one; repeatable, the lists add up.", flag="--aov", multiple=True),
    Setting("no_background", "render", "transparent", Flag(),
            "Transparent background (alpha 0).", toml="no_background", flag="--no-background"),
    Setting("camera_position", "camera", "position", POSITION, "Camera position (world).",
            toml="position", flag="--camera-position", conflicts=("camera_direction",),
            implies=(("direction", None),)),
    Setting("camera_direction", "camera", "direction", DIRECTION,
            "Look along this direction (world), from where the scene fits the view (f3d's "
            "option; -1,-1,-1 gives a three-quarter view).", toml="direction",
            flag="--camera-direction", implies=(("position", None),)),
    Setting("camera_zoom_factor", "camera", "zoom", Number(*ZOOM_RANGE),
            "Zoom by this factor once the scene is framed: the field of view (or the "
            "orthographic height) divided by it.", toml="zoom_factor",
            flag="--camera-zoom-factor"),
    Setting("camera_focal_point", "camera", "focal_point", POSITION,
            "Point the camera looks at.", toml="focal_point", flag="--camera-focal-point"),
    Setting("camera_view_up", "camera", "view_up", DIRECTION, "Camera view-up direction.",
            toml="view_up", flag="--camera-view-up"),
    Setting("camera_view_angle", "camera", "view_angle", Number(*VIEW_ANGLE_RANGE),
            "Vertical field of view in degrees.", toml="view_angle",
            flag="--camera-view-angle"),
    Setting("camera_orthographic", "camera", "orthographic", Flag(), "Parallel projection.",
            toml="orthographic", flag="--camera-orthographic"),
    Setting("camera_azimuth_angle", "camera", "azimuth", Number(),
            "Turn the camera about the view-up axis through the focal point (degrees).",
            toml="azimuth", flag="--camera-azimuth-angle"),
    Setting("camera_elevation_angle", "camera", "elevation", Number(),
            "Turn the camera up about its right axis through the focal point (degrees).",
            toml="elevation", flag="--camera-elevation-angle"),
    Setting("up", "camera", "up", Choice(UP_AXES, signs=True), "World up axis.",
            toml="up", flag="--up"),
    Setting("turntable", "batch", "turntable", Integer(1, MAX_TURNTABLE),
            "Render N views around the view-up axis through the focal point: view k "
            "(0..N-1) turned by the azimuth + 360*k/N degrees.", flag="--turntable",
            conflicts=("view",)),
    Setting("view", "batch", "view", ViewName(),
            "Render the scene file's view NAME ([[view]]); repeatable [every view of the "
            "file].", flag="--view", multiple=True, conflicts=("turntable",)),
    Setting("lights", "lights", "lights", LightSpec(),
            "directional:X,Y,Z[:R,G,B] (direction towards the light) or point:X,Y,Z[:R,G,B] "
            "(position). Repeatable. Replaces the scene's lights.", flag="--light",
            multiple=True),
    Setting("ambient", "ambient", "ambient", INTENSITY_COLOR,
            "Ambient intensity Ia.", toml="color", flag="--ambient"),
    Setting("color", "material", "color", COLOR, "Diffuse colour Od of every object.",
            toml="color", flag="--color"),
    Setting("material", "material", "terms", MaterialTerms(),
            "ka=..,kd=..,ks=..,ns=.. of every object.", flag="--material"),
    Setting("ka", "material", "ka", INTENSITY, "Ambient weight ka.", toml="ka"),
    Setting("kd", "material", "kd", INTENSITY, "Diffuse weight kd.", toml="kd"),
    Setting("ks", "material", "ks", INTENSITY, "Specular weight ks.", toml="ks"),
    Setting("ns", "material", "ns", Number(0.0, MAX_EXPONENT), "Specular exponent ns.",
            toml="ns"),
    Setting("specular_color", "material", "specular_color", COLOR,
            "Specular colour Os of every object.", toml="specular_color",
            flag="--specular-color"),
    Setting("specular_model", "render", "specular_model", Choice(SPECULAR_MODELS),
            "blinn: (N.H)^ns; phong: (R.V)^ns.", toml="specular_model",
            flag="--specular-model"),
    Setting("crease_angle", "render", "crease_angle", ANGLE,
            "Split vertex normals where faces meet at more than this angle.",
            toml="crease_angle", flag="--crease-angle", overrides_objects="crease_angle"),
    Setting("recompute_normals", "render", "recompute_normals", Flag(),
            "Ignore the normals stored in the file.", toml="recompute_normals",
            flag="--recompute-normals"),
    Setting("perspective_correct", "render", "perspective_correct", Flag(),
            "Interpolate attributes perspective-correctly (default: in screen space).",
            toml="perspective_correct", flag="--perspective-correct"),
    Setting("backface_culling", "render", "backface_culling", Flag(),
            "Do not draw back faces.", toml="backface_culling", flag="--backface-culling"),
    Setting("fast_phong_tolerance", "render", "fast_phong_tolerance",
            Number(0.0, cli_inf=True),
            "fast-phong: shade a triangle with exact Phong where its estimated error exceeds "
            "this fraction of full intensity; inf shows the raw method.",
            toml="fps_tolerance", flag="--fps-tolerance", shown_default="1/255",
            implies=(("tolerance", None),)),
    Setting("tolerance", "render", "tolerance", Number(0.0, 255.0),
            "auto: the largest difference from the --shading phong image allowed at any "
            "pixel, in 8-bit levels (linear values times 255); fast-phong: its fallback "
            "tolerance in levels (--fps-tolerance L/255).", toml="tolerance",
            flag="--tolerance", conflicts=("fast_phong_tolerance",), shown_default="1"),
    Setting("fast_phong_eval", "render", "fast_phong_eval", Choice(FAST_PHONG_EVALUATIONS),
            "fast-phong: evaluate the quadratics directly, or by forward differences along "
            "scan lines (two float32 additions per pixel).", toml="fps_eval",
            flag="--fps-eval"),
    Setting("drop_invalid", "render", "drop_invalid", Flag(),
            "Drop the faces that use vertices with NaN, infinite or huge coordinates (or "
            "out-of-range indices), with a warning, instead of refusing the mesh.",
            toml="drop_invalid", flag="--drop-invalid"),
    Setting("max_pixels", "run", "max_pixels", Integer(1),
            "Refuse images with more pixels than this (a guard against typos such as "
            "--resolution 10000,10000).", flag="--max-pixels", default=8192 * 8192),
    Setting("max_samples", "run", "max_samples", Integer(1),
            "Refuse renders of more samples in all than this: width x height x N x N for "
            "--samples N (a bound on the work, as --max-pixels is on the image's size).",
            flag="--max-samples", default=MAX_SAMPLES_DEFAULT),
    Setting("threads", "run", "threads", Integer(1, MAX_THREADS),
            "Threads sharing the rasterization; the image does not depend on it (a second "
            "thread pays on the largest meshes only).", flag="--threads", default=1),
    Setting("bit_depth", "run", "bit_depth", Choice(("8", "16")),
            "PNG or TIFF bits per channel (a JPEG is 8-bit, an EXR 32-bit float).",
            flag="--bit-depth", default="8"),
    Setting("png_compression", "run", "png_compression", Integer(0, 9),
            "PNG zlib level: 0 stores the pixels uncompressed, 9 makes the smallest files "
            "(several times slower to write).", flag="--png-compression",
            default=PNG_COMPRESSION),
    Setting("quality", "run", "quality", Integer(1, 100), "JPEG quality.", flag="--quality",
            default=JPEG_QUALITY),
    Setting("depfile", "run", "depfile", OutputFile(),
            "Write a Make dependency file: the images as targets, every file read as "
            "prerequisites (as cc -MD -MP).", flag="--depfile"),
    Setting("contact_sheet", "run", "contact_sheet", OutputFile(),
            "Also write FILE.png after the images: one grid of their thumbnails, each "
            "captioned with its model, shading and view.", flag="--contact-sheet"),
    Setting("debug_methods", "run", "debug_methods", Flag(),
            "Also write NAME.methods.png beside each image NAME.EXT: each pixel in the colour "
            "of the method whose formula shaded it (flat grey, Gouraud blue, Phong green, "
            "fast-phong red): auto's choices and fast-phong's fallbacks at a glance.",
            flag="--debug-methods"),
    Setting("as_json", "run", "as_json", Flag(), "Print a JSON report on stdout.",
            flag="--json"),
    Setting("quiet", "run", "quiet", Flag(), "Print nothing but errors.", flag="--quiet",
            short_flag="-q"),
    Setting("debug", "run", "debug", Flag(), "Show tracebacks of internal errors.",
            flag="--debug"),
)
"""Every setting, in the order ``polyshade render --help`` lists them."""

BY_NAME: dict[str, Setting] = {s.name: s for s in SETTINGS}

_MODELS = {"render": RenderSettings, "camera": CameraSettings, "material": Material}


def model_default(setting: Setting) -> Any:
    """The setting's default: the scene model's (``RenderSettings``, ``CameraSettings``,
    ``Material``, ``DEFAULT_AMBIENT``) or, for the command line's own settings, ``default``;
    None where there is none (the camera frames the scene, the scene's lights are used)."""
    if setting.section == "ambient":
        return DEFAULT_AMBIENT
    model = _MODELS.get(setting.section)
    if model is None:
        return setting.default
    if setting.field == "resolution":
        defaults = model()
        return (defaults.width, defaults.height)
    return getattr(model(), setting.field, None)


def help_text(setting: Setting) -> str:
    """The help text with the default in brackets (not for flags, nor where click shows
    the command line's own default)."""
    value = model_default(setting)
    if setting.shown_default is not None:
        shown = setting.shown_default
    elif value is None or isinstance(value, bool) or setting.default is not None:
        return setting.help
    else:
        shown = _shown(value)
    return f"{setting.help.removesuffix('.')} [{shown}]."


def _shown(value: Any) -> str:
    """A default as the command line writes it: ``1024,768``, ``0.1,0.1,0.1``, ``30``."""
    if isinstance(value, tuple):
        return ",".join(_shown(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)

MATERIAL_TERMS = tuple(BY_NAME[name] for name in ("ka", "kd", "ks", "ns"))
"""The material's scalar terms, given together by ``--material``."""


def in_file(section: str) -> dict[str, Setting]:
    """The settings a scene file's ``section`` table holds, by key."""
    return {s.toml: s for s in SETTINGS if s.section == section and s.toml is not None}


# --- combinations ------------------------------------------------------------------------------

OUTPUT_ONLY: dict[str, tuple[tuple[str, ...], Callable[[Any], bool]]] = {
    "bit_depth": ((".png", ".tif", ".tiff"), lambda value: value != "8"),
    "aov": ((".exr",), bool),
    "png_compression": ((".png",), lambda value: value != PNG_COMPRESSION),
    "quality": ((".jpg", ".jpeg"), lambda value: value != JPEG_QUALITY),
}
"""Settings that apply to some output formats only: the suffixes, and which values matter
(``--bit-depth 8`` changes nothing on an EXR, ``--bit-depth 16`` would be ignored)."""


def check_combinations(given: Mapping[str, Any],
                       spelled: Callable[[str], str] | None = None) -> None:
    """Refuse command-line options given together that contradict each other
    (``Setting.conflicts``): one ``InputError`` naming both, e.g. ``--background: cannot be
    combined with --no-background``. ``given`` maps setting names to the values given
    (flags count when true); ``spelled`` names a setting (default ``spell``: its flag). A
    scene file may hold both: its settings are defaults, which the command line
    overrides."""
    spelled = spelled or spell
    for name, value in given.items():
        if value is False:
            continue
        for other in BY_NAME[name].conflicts:
            if given.get(other, False) is not False:
                raise InputError(f"{spelled(name)}: cannot be combined with "
                                 f"{spelled(other)}")


def check_output(given: Mapping[str, Any], suffix: str) -> None:
    """Refuse a setting given for an output format it does not apply to (``OUTPUT_ONLY``),
    e.g. ``--bit-depth 16`` with an ``.exr`` output."""
    for name, (suffixes, matters) in OUTPUT_ONLY.items():
        if name in given and matters(given[name]) and suffix.lower() not in suffixes:
            raise InputError(f"{spell(name)}: applies to {', '.join(suffixes)} outputs only, "
                             f"not {suffix}")


def both_names(name: str) -> str:
    """A setting's flag and its scene-file key together, for the messages of checks that
    cannot tell which the value came from: ``--camera-position / [camera] position``."""
    setting = BY_NAME[name]
    return f"{setting.flag} / [{setting.section}] {setting.toml}"


def flag_spelling(name: str, both: bool) -> str:
    """The command line's spelling of settings in messages (``errors.spelling``): a
    setting's flag; with ``both``, its flag and scene-file key (``both_names``)."""
    return both_names(name) if both else spell(name)


Speller = Callable[[str, bool], str]
"""Names a setting in a message: its schema name, and ``both`` (a file or an option may
have given it), to the words."""

_spellers: list[Speller] = [flag_spelling]
"""How messages name settings, the innermost ``spelling`` last: the command line's flags
where no ``spelling`` block runs."""


def setting_name(name: str, both: bool = False) -> str:
    """How a message names the setting ``name``: as the caller spells it, the command line
    by its flag (with ``both``, its flag and scene-file key: ``--camera-position / [camera]
    position``), the library by its keyword (``camera_position``: ``spelling``)."""
    return _spellers[-1](name, both)


class spelling:  # lower case: used as ``with spelling(speller):``
    """Name settings by ``speller`` in the messages made while the block runs (the
    library's keywords)."""

    def __init__(self, speller: Speller) -> None:
        self.speller = speller

    def __enter__(self) -> None:
        _spellers.append(self.speller)

    def __exit__(self, *exc_info: object) -> None:
        _spellers.pop()


def spell(name: str) -> str:
    """How a setting is named on the command line: its flag (else its scene-file key)."""
    setting = BY_NAME[name]
    return setting.flag or setting.toml or name


# --- the command line's values applied to a scene ----------------------------------------------


def apply_overrides(scene: Scene, given: Mapping[str, Any]) -> Scene:
    """The scene with the settings in ``given`` (by name: those actually given on the command
    line) replacing its values; ``run`` settings are the command line's own and change
    nothing here.

    ``render`` and ``camera`` settings replace their fields; ``material`` settings every
    object's material (``--material`` its terms), recorded in its ``material_given``;
    ``--light`` the scene's lights (when any is given) and ``--ambient`` its ambient term;
    a setting with ``overrides_objects`` also clears that field of every object, so the
    command line's value applies to all of them.
    """
    sections: dict[str, dict[str, Any]] = {"render": {}, "camera": {}, "material": {}}
    cleared = {}
    for name, value in given.items():
        setting = BY_NAME[name]
        if setting.section not in sections:
            continue
        if setting.field == "resolution":
            sections["render"].update(width=value[0], height=value[1])
        elif setting.field == "terms":
            sections["material"].update(value)
        else:
            sections[setting.section][setting.field] = value
        sections[setting.section].update(
            {f: v for f, v in setting.implies if f not in sections[setting.section]})
        if setting.overrides_objects:
            cleared[setting.overrides_objects] = None
    objects = tuple(replace(obj, material=replace(obj.material, **sections["material"]),
                            material_given=obj.material_given | set(sections["material"]),
                            **cleared) for obj in scene.objects)
    return replace(scene, render=replace(scene.render, **sections["render"]),
                   camera=replace(scene.camera, **sections["camera"]), objects=objects,
                   lights=tuple(given["lights"]) if given.get("lights") else scene.lights,
                   ambient=given.get("ambient", scene.ambient))
