"""``polyshade info INPUT...``: what a mesh file holds (or each mesh of a scene file) and
whether it is well formed.

Counts from the triangles as ``render`` reads them (``library.load_meshes``): vertices,
triangles (and the file's polygons they were triangulated from), bounds, stored normals and
colours, the file's materials (with the terms they set: MTL Ka, Ks, Ns), degenerate
triangles, and the edges: boundary edges (one triangle), non-manifold ones (more than two)
and inconsistently wound ones (two triangles running the edge the same way, so that one of
them faces inwards: two-sided lighting then shades them as seen from opposite sides), and
the connected components. The edges and components are those of the surface: vertices at
one position count as one, as they do for the vertex normals (a cube stored with a vertex
per face corner is closed)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import click
import numpy as np

from polyshade_cli.cli.plan import read_input
from polyshade_cli.cli.reports import one_line
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library import (
    coincident_vertices,
    connected_components,
    edge_counts,
    face_normals,
    load_meshes,
)
from polyshade_cli.scene import schema


def mesh_report(mesh: MeshData) -> dict:
    """The facts of a loaded mesh, as ``polyshade info --json`` prints them."""
    vertices, faces = mesh.vertices, mesh.faces
    used = np.zeros(len(vertices), dtype=bool)  # a mask, not np.unique: no sort nor hash
    used[faces] = True
    labels, positions = coincident_vertices(vertices)  # seams are not edges of the surface
    welded = labels[faces]
    boundary, non_manifold, inconsistent = edge_counts(welded, positions)
    lo = vertices[used].min(axis=0) if used.any() else np.zeros(3)
    hi = vertices[used].max(axis=0) if used.any() else np.zeros(3)
    return {
        "file": str(mesh.path),
        "vertices": int(len(vertices)),
        "triangles": int(len(faces)),
        "polygons": (int(len(faces)) if mesh.polygons is None
                     else int(len(np.unique(mesh.polygons)))),
        "bounds": [lo.tolist(), hi.tolist()],
        "normals": mesh.normals is not None,
        "colors": mesh.colors is not None,
        "color_sources": list(mesh.color_sources) if mesh.colors is not None else [],
        "materials": {m.name: ({} if m.kd is None else {"Kd": list(m.kd)}) | m.terms
                      for m in mesh.materials},
        "degenerate_triangles": int((~face_normals(vertices, faces).any(axis=1)).sum()),
        "boundary_edges": boundary,
        "non_manifold_edges": non_manifold,
        "inconsistent_edges": inconsistent,
        "positions": int(positions),
        "components": connected_components(welded, positions),
        "closed": boundary == 0 and non_manifold == 0,
        "warnings": list(mesh.warnings),
    }


# where the colours come from (``MeshData.color_sources``), as the report says it
COLOR_SOURCES = {("vertex",): "per vertex", ("mtl_kd",): "from MTL Kd",
                 ("vertex", "mtl_kd"): "per vertex times MTL Kd"}


def report_lines(report: dict) -> list[str]:
    """The report for people, a line each."""
    lo, hi = report["bounds"]
    stored = ["normals"] if report["normals"] else []
    if report["colors"]:
        stored.append(f"colors ({COLOR_SOURCES[tuple(report['color_sources'])]})")
    return [
        (f"{report['scene']}: object[{report['object']}]: {report['file']}"
         if "scene" in report else f"{report['file']}"),
        f"  {report['triangles']:,} triangles"
        + (f" (from {report['polygons']:,} polygons)"
           if report["polygons"] != report["triangles"] else "")
        + f", {report['vertices']:,} vertices at "
        f"{report['positions']:,} positions, {report['components']:,} connected "
        "component(s)",
        "  bounds " + " .. ".join("(" + ", ".join(f"{c:.6g}" for c in p) + ")"
                                  for p in (lo, hi)),
        f"  stored: {', '.join(stored) if stored else 'positions only'}",
        *([f"  materials: {', '.join(report['materials'])}"] if report["materials"] else []),
        f"  {'closed' if report['closed'] else 'open'}: {report['boundary_edges']:,} "
        f"boundary, {report['non_manifold_edges']:,} non-manifold and "
        f"{report['inconsistent_edges']:,} inconsistently wound edges; "
        f"{report['degenerate_triangles']:,} degenerate triangles",
        *(f"  warning: {w}" for w in report["warnings"]),
    ]


@click.command(short_help="Describe meshes: counts, bounds, and whether they are well formed.")
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True,
                type=click.Path(path_type=Path, dir_okay=True))
@click.option("--json", "as_json", is_flag=True,
              help="Print a JSON report on stdout (a list of them for several meshes).")
@click.option("--drop-invalid", is_flag=True, help=schema.BY_NAME["drop_invalid"].help)
def info(inputs: tuple[Path, ...], as_json: bool, drop_invalid: bool) -> None:
    """Describe each INPUT (a mesh: .obj, .ply, .stl, .off; or a scene: .toml, each of its
    objects' meshes) as render reads it: vertices, triangles and polygons, bounds, stored
    normals and colours, materials, degenerate triangles, boundary, non-manifold and
    inconsistently wound edges, connected components."""
    reports = [report for path in inputs for report in input_reports(path, drop_invalid)]
    if as_json:
        click.echo(json.dumps(reports[0] if len(reports) == 1 else reports))
        return
    for report in reports:
        for line in report_lines(report):
            click.echo(one_line(line))


def input_reports(path: Path, drop_invalid: bool) -> list[dict]:
    """The reports of one input: a mesh's, or those of a scene file's objects (each naming
    the scene and the object, K from 1), each mesh loaded once as render loads it (with
    the scene's ``drop_invalid`` unless ``drop_invalid`` is given)."""
    scene = read_input(path)
    if drop_invalid:
        scene = replace(scene, render=replace(scene.render, drop_invalid=True))
    meshes = load_meshes(scene)
    by_mesh = {mesh: mesh_report(data) for mesh, data in meshes.items()}
    if scene.source is None:
        return list(by_mesh.values())
    return [{"scene": str(path), "object": k, **by_mesh[obj.mesh]}
            for k, obj in enumerate(scene.objects, 1)]
