"""Generate the example meshes bundled with polyshade's scenes.

Run from the repository root::

    python scenes/generate_meshes.py            # writes scenes/meshes/*
    python scenes/generate_meshes.py --out DIR  # writes into DIR instead

Only NumPy is used. Every mesh is built by a small function below, checked (closed meshes:
every edge used exactly once in each direction, positive signed volume, faces pointing away
from the centre) and written by our own byte-deterministic PLY / OBJ writers, so running the
script twice gives identical files.

Conventions: triangles are wound counter-clockwise seen from outside (right-hand rule gives
the outward normal); +Y is up; all meshes are centred on the origin except ``ground.obj``,
which lies in the plane y = 0.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from polyshade_cli.shapes import cube, cylinder, ground, icosahedron, icosphere, normalize, torus

# --------------------------------------------------------------------------- helpers


def _triangulate(faces: np.ndarray) -> np.ndarray:
    """Fan-triangulate polygons ``faces`` (F, K) the way OBJ loaders do: (0, i, i+1).

    Returns (F (K-2), 3) int64 with the winding of the polygons kept.
    """
    k = faces.shape[1]
    tris = [faces[:, [0, i, i + 1]] for i in range(1, k - 1)]
    return np.stack(tris, axis=1).reshape(-1, 3).astype(np.int64)


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume enclosed by triangles ``faces`` (F, 3) over ``vertices`` (V, 3).

    Positive when a closed mesh is wound counter-clockwise seen from outside.
    """
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", v0, np.cross(v1, v2)).sum() / 6.0)


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit right-hand-rule normals (F, 3) of triangles ``faces`` (F, 3) over ``vertices``
    (V, 3)."""
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    return normalize(np.cross(v1 - v0, v2 - v0))


def check_closed_outward(
    name: str, vertices: np.ndarray, faces: np.ndarray, outward: np.ndarray
) -> None:
    """Assert that a triangle mesh is closed, consistently wound and faces outward.

    ``vertices`` (V, 3), ``faces`` (F, 3) int, ``outward`` (F, 3): a reference outward
    direction per face (e.g. centroid minus centre). Checks that every directed edge occurs
    exactly once and its reverse too (closed, manifold, consistent winding), that no vertex
    is duplicated or unused, that the signed volume is positive and that every face normal
    points along ``outward``.
    """
    edges = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    n = len(vertices)
    keys = edges[:, 0] * n + edges[:, 1]
    rev = edges[:, 1] * n + edges[:, 0]
    if len(np.unique(keys)) != len(keys):
        raise AssertionError(f"{name}: a directed edge occurs twice (inconsistent winding)")
    if not np.isin(rev, keys).all():
        raise AssertionError(f"{name}: mesh is not closed")
    if len(np.unique(np.round(vertices, 9), axis=0)) != n:
        raise AssertionError(f"{name}: duplicate vertices")
    if len(np.unique(faces)) != n:
        raise AssertionError(f"{name}: unused vertices")
    if signed_volume(vertices, faces) <= 0.0:
        raise AssertionError(f"{name}: signed volume is not positive")
    if (np.einsum("ij,ij->i", face_normals(vertices, faces), outward) <= 0.0).any():
        raise AssertionError(f"{name}: a face points inwards")


def _centroids(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Centroids (F, 3) of triangles ``faces`` (F, 3) over ``vertices`` (V, 3)."""
    return vertices[faces].mean(axis=1)


# --------------------------------------------------------------------------- meshes


# --------------------------------------------------------------------------- writers


def write_ply(
    path: Path, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray | None = None
) -> None:
    """Write a binary little-endian PLY: float32 ``vertices`` (V, 3) and optional ``normals``
    (V, 3) as x y z [nx ny nz], int32 triangle ``faces`` (F, 3) as uchar-counted lists."""
    props = ["x", "y", "z"] + (["nx", "ny", "nz"] if normals is not None else [])
    vdata = vertices if normals is None else np.concatenate([vertices, normals], axis=1)
    vdata = np.ascontiguousarray(vdata, dtype="<f4")
    fdata = np.zeros(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    fdata["n"] = 3
    fdata["v"] = faces
    header = ["ply", "format binary_little_endian 1.0", "comment polyshade example mesh"]
    header += [f"element vertex {len(vdata)}"] + [f"property float {p}" for p in props]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
    header += ["end_header"]
    path.write_bytes(("\n".join(header) + "\n").encode("ascii") + vdata.tobytes() + fdata.tobytes())


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Write a Wavefront OBJ: ``vertices`` (V, 3) with 8 decimals, polygon ``faces`` (F, K)
    with 1-based indices."""
    lines = ["# polyshade example mesh"]
    lines += ["v " + " ".join(f"{x + 0.0:.8f}" for x in row) for row in vertices]
    lines += ["f " + " ".join(str(int(i) + 1) for i in row) for row in faces]
    path.write_text("\n".join(lines) + "\n", encoding="ascii", newline="\n")


# --------------------------------------------------------------------------- main


def build_all(out: Path) -> dict[str, int]:
    """Build, check and write every mesh into ``out``; returns triangles per file name."""
    out.mkdir(parents=True, exist_ok=True)
    counts: dict[str, int] = {}

    v, f, n = icosphere(4)
    check_closed_outward("sphere", v, f, _centroids(v, f))
    write_ply(out / "sphere.ply", v, f, n)
    counts["sphere.ply"] = len(f)

    v, f = icosahedron()
    check_closed_outward("icosahedron", v, f, _centroids(v, f))
    write_obj(out / "icosahedron.obj", v, f)
    counts["icosahedron.obj"] = len(f)

    v, f = cylinder()
    c = _centroids(v, f)
    check_closed_outward("cylinder", v, f, c)  # every face's centroid lies on its outer side
    write_ply(out / "cylinder.ply", v, f)
    counts["cylinder.ply"] = len(f)

    v, f, n = torus()
    c = _centroids(v, f)
    ring = normalize(c * [1.0, 0.0, 1.0])  # nearest point on the ring circle (R = 1)
    check_closed_outward("torus", v, f, c - ring)
    write_ply(out / "torus.ply", v, f, n)
    counts["torus.ply"] = len(f)

    v, q = cube()
    f = _triangulate(q)
    check_closed_outward("cube", v, f, _centroids(v, f))
    write_obj(out / "cube.obj", v, q)
    counts["cube.obj"] = len(f)

    v, f = ground()
    if not (face_normals(v, f) @ np.array([0.0, 1.0, 0.0]) > 0.999).all():
        raise AssertionError("ground: normals are not +Y")
    write_obj(out / "ground.obj", v, f)
    counts["ground.obj"] = len(f)
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).resolve().parent / "meshes",
        help="output directory (default: scenes/meshes next to this script)",
    )  # fmt: skip
    args = parser.parse_args()
    for name, count in build_all(args.out).items():
        print(f"{args.out / name}: {count} triangles")


if __name__ == "__main__":
    main()
