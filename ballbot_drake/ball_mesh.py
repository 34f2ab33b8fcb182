"""The ball's own tetrahedral mesh: a geodesic icosphere fanned to its centre.

``contact.ball_mesh: icosphere`` gives the compliant ball this mesh in place
of Drake's sphere mesh (``contact.ball_mesh: drake``, refined from an
octahedron to ``contact.ball_resolution_hint``).  Every face of an
icosahedron is divided into ``frequency``^2 triangles by a triangular grid
(``contact.ball_icosphere_frequency``; frequency 2^k is the grid of k
midpoint subdivisions), the grid's points pushed out onto the sphere, and
each of the 20 n^2 surface triangles joined to the centre as a tetrahedron.
Drake gives a compliant .vtk volume mesh the pressure E d / d_max, d a
vertex's distance to the mesh's boundary: zero on the surface, E at the
centre, linear in each tetrahedron (``MakeVolumeMeshPressureField``), the
pressure law of its own sphere field.

Why: each polygon of the ball's contact patch is a contact constraint for
SAP.  Drake's 0.01 m mesh (8192 triangles, their areas within a factor 2.1)
gives a rolling ball's patch 42 to 92 polygons; the icosphere of frequency
14 (3920 triangles, within 1.8) 32 to 42.  docs/time_step.md#the-balls-mesh
measures it: about a tenth faster a step, and not the default (off the
convergence grid its recovery edge moves with the step).

Orientation: one face centre points straight up (so one points straight
down) and that face's vertices lie at azimuths 90, 210 and 330 degrees, the
wheels' directions (``robot.wheel_azimuths_deg``' default).  The mesh is
then unchanged by the turns through 120 degrees about the vertical and by
the mirrors through the vertical planes at azimuths 30, 90 and 150 degrees:
the robot's symmetry group, so the model stays exactly three-fold
symmetric.

The mesh goes to Drake as the text of a legacy VTK unstructured grid
(``vtk_text``), in memory (``drake_mesh``): nothing is written to disk.
"""

import functools
import math

import numpy as np

__all__ = ["icosphere", "vtk_text", "drake_mesh", "surface_triangle_count"]

_PHI = (1.0 + math.sqrt(5.0)) / 2.0


def _icosahedron() -> tuple[np.ndarray, list[tuple[int, int, int]]]:
    """The unit icosahedron's 12 vertices and 20 faces (outward, counter-
    clockwise seen from outside)."""
    p = _PHI
    v = np.array([
        [0, 1, p], [0, -1, p], [0, 1, -p], [0, -1, -p],
        [1, p, 0], [-1, p, 0], [1, -p, 0], [-1, -p, 0],
        [p, 0, 1], [p, 0, -1], [-p, 0, 1], [-p, 0, -1],
    ], dtype=float)
    v /= np.linalg.norm(v[0])
    # Faces: the triples of mutually adjacent vertices (edge length 2 before
    # scaling), ordered outward.
    edge = np.linalg.norm(v[0] - v[1])
    n = len(v)
    adj = [[np.isclose(np.linalg.norm(v[i] - v[j]), edge) for j in range(n)] for i in range(n)]
    faces = []
    for i in range(n):
        for j in range(i + 1, n):
            for k in range(j + 1, n):
                if adj[i][j] and adj[j][k] and adj[i][k]:
                    a, b, c = i, j, k
                    if np.cross(v[b] - v[a], v[c] - v[a]) @ (v[a] + v[b] + v[c]) < 0:
                        b, c = c, b
                    faces.append((a, b, c))
    assert len(faces) == 20
    return v, faces


def _orientation(v: np.ndarray) -> np.ndarray:
    """R: the face centre along (1, 1, 1) up, its vertex (0, 1, phi) at
    azimuth 90 degrees (the face's other vertices then at 210 and 330)."""
    a = np.cross([1.0, 1.0, 1.0], [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    t = math.acos(1.0 / math.sqrt(3.0))
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    up = np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K
    w = up @ v[0]
    turn = math.pi / 2 - math.atan2(w[1], w[0])
    c, s = math.cos(turn), math.sin(turn)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ up


def icosphere(radius: float, frequency: int) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (N, 3), tetrahedra (M, 4)) of the ball's mesh.

    Vertex 0 is the centre; the others lie on the sphere of ``radius``.
    Each tetrahedron is (a, b, c, centre) with a positive volume
    (b - a) x (c - a) . (centre - a) > 0 (Drake's convention), a, b, c a
    surface triangle.  Deterministic: the same arguments give the same
    arrays, bit for bit.
    """
    if not isinstance(frequency, int) or isinstance(frequency, bool) or frequency < 1:
        raise ValueError(f"the icosphere's frequency must be a positive integer, got {frequency!r}")
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"the icosphere's radius must be positive, got {radius!r}")
    base, faces = _icosahedron()
    R = _orientation(base)
    n = frequency
    index: dict[tuple, int] = {}
    points = [np.zeros(3)]

    def vertex(weights: dict[int, int]) -> int:
        # A grid point is the same on every face that holds it: key it by
        # its integer weights on the icosahedron's vertices, and compute it
        # once, in a fixed order.
        key = tuple(sorted((i, w) for i, w in weights.items() if w))
        if key not in index:
            p = sum(w * base[i] for i, w in key) / n
            p = R @ (p / np.linalg.norm(p))
            index[key] = len(points)
            points.append(radius * p)
        return index[key]

    triangles = []
    for a, b, c in faces:
        def grid(i, j, a=a, b=b, c=c):  # i steps toward b, j toward c
            weights = {a: 0, b: 0, c: 0}
            weights[a] += n - i - j
            weights[b] += i
            weights[c] += j
            return vertex(weights)

        for i in range(n):
            for j in range(n - i):
                triangles.append((grid(i, j), grid(i + 1, j), grid(i, j + 1)))
                if i + j < n - 1:
                    triangles.append((grid(i + 1, j), grid(i + 1, j + 1), grid(i, j + 1)))
    vertices = np.array(points)
    tets = np.array([(a, c, b, 0) for a, b, c in triangles], dtype=np.int64)
    return vertices, tets


def surface_triangle_count(frequency: int) -> int:
    return 20 * frequency * frequency


def vtk_text(vertices: np.ndarray, tets: np.ndarray) -> str:
    """A legacy ASCII VTK unstructured grid of tetrahedra (cell type 10)."""
    lines = ["# vtk DataFile Version 3.0", "ballbot ball: geodesic icosphere fanned to its centre",
             "ASCII", "DATASET UNSTRUCTURED_GRID", f"POINTS {len(vertices)} double"]
    lines += [f"{x!r} {y!r} {z!r}" for x, y, z in vertices.tolist()]
    lines.append(f"CELLS {len(tets)} {5 * len(tets)}")
    lines += [f"4 {a} {b} {c} {d}" for a, b, c, d in tets.tolist()]
    lines.append(f"CELL_TYPES {len(tets)}")
    lines += ["10"] * len(tets)
    return "\n".join(lines) + "\n"


@functools.lru_cache(maxsize=8)
def _cached_vtk_text(radius: float, frequency: int) -> str:
    return vtk_text(*icosphere(radius, frequency))


def drake_mesh(radius: float, frequency: int):
    """The mesh as a Drake ``Mesh`` shape, held in memory (its text made
    once per process; Drake computes its pressure field at each build)."""
    from pydrake.common import MemoryFile
    from pydrake.geometry import InMemoryMesh, Mesh

    text = _cached_vtk_text(float(radius), int(frequency))
    name = f"ball_icosphere_r{radius:g}_f{frequency}.vtk"
    return Mesh(InMemoryMesh(mesh_file=MemoryFile(text, ".vtk", name)))
