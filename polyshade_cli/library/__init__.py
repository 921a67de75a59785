"""The library: polyshade's renderer for Python, which the command line renders through.

``render`` makes one image of a mesh (a file, a ``trimesh`` object, arrays) or a scene;
``Renderer`` keeps a scene loaded and prepared for many views and shadings; both give an
``Image`` of NumPy arrays that ``save`` writes as the command line does. Settings are the
command line's options as keywords (``library.keywords``). Every bad argument raises
``InputError`` (a ``ValueError``) before any work. See docs/python.md.

Besides ``__all__``, the ``PLANNING`` names serve clients that plan and check runs of their
own before rendering them (the command line: every input loaded and every camera checked
before the first image is written): the renderer's checks and its memory figure.
"""

from polyshade_cli.errors import InputError
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library.compose import check_camera as check_camera
from polyshade_cli.library.compose import load_meshes as load_meshes
from polyshade_cli.library.compose import validate_scene as validate_scene
from polyshade_cli.library.image import Image, ImageWriter
from polyshade_cli.library.keywords import KEYWORDS
from polyshade_cli.library.meshes import mesh_data
from polyshade_cli.library.renderer import Renderer, render
from polyshade_cli.pipeline.composite import SAMPLE_BAND as SAMPLE_BAND
from polyshade_cli.pipeline.normals import face_normals as face_normals
from polyshade_cli.pipeline.topology import coincident_vertices as coincident_vertices
from polyshade_cli.pipeline.topology import connected_components as connected_components
from polyshade_cli.pipeline.topology import edge_counts as edge_counts
from polyshade_cli.pipeline.topology import inconsistent_edges as inconsistent_edges
from polyshade_cli.pipeline.topology import winding_is_consistent as winding_is_consistent
from polyshade_cli.scene.model import Light, Material, Scene, SceneObject, View
from polyshade_cli.shading import METHODS
from polyshade_cli.shading.registry import REFUSED_UNLESS_USED as REFUSED_UNLESS_USED
from polyshade_cli.shading.registry import ignored_method_options as ignored_method_options
from polyshade_cli.shading.registry import unused_method_options as unused_method_options

__all__ = ["KEYWORDS", "METHODS", "Image", "ImageWriter", "InputError", "Light", "Material",
           "MeshData", "Renderer", "Scene", "SceneObject", "View", "mesh_data", "render"]

PLANNING = ["REFUSED_UNLESS_USED", "SAMPLE_BAND", "check_camera", "coincident_vertices",
            "connected_components", "edge_counts", "face_normals", "ignored_method_options",
            "inconsistent_edges", "load_meshes", "unused_method_options", "validate_scene",
            "winding_is_consistent"]
