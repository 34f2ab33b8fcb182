"""The project's ball mesh (ball_mesh.py): a geodesic icosphere fanned to
its centre, oriented for the robot's symmetry, and its use as the ball's
compliant geometry (contact.ball_mesh: icosphere)."""

import math

import numpy as np
import pytest
from pydrake.geometry import HydroelasticContactRepresentation, VolumeElement, VolumeMesh
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from ballbot_drake.ball_mesh import icosphere, surface_triangle_count, vtk_text
from ballbot_drake.model import add_ball_alone
from ballbot_drake.params import ConfigError, load_config, validate

R = 0.125


def rot_z(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def mirror_through(azimuth_deg):
    """The mirror through the vertical plane at this azimuth."""
    a = math.radians(azimuth_deg)
    n = np.array([-math.sin(a), math.cos(a), 0.0])  # the plane's normal
    return np.eye(3) - 2.0 * np.outer(n, n)


@pytest.mark.parametrize("frequency", [1, 2, 5, 14])
def test_counts_centre_and_vertices_on_the_sphere(frequency):
    V, T = icosphere(R, frequency)
    assert len(T) == surface_triangle_count(frequency) == 20 * frequency ** 2
    assert len(V) == 10 * frequency ** 2 + 2 + 1  # Euler: V - E + F = 2, plus the centre
    np.testing.assert_array_equal(V[0], np.zeros(3))
    np.testing.assert_allclose(np.linalg.norm(V[1:], axis=1), R, rtol=1e-14)
    assert np.all(T[:, 3] == 0) and set(T[:, :3].ravel()) == set(range(1, len(V)))


@pytest.mark.parametrize("frequency", [1, 3, 14])
def test_tetrahedra_have_positive_volume_and_fill_the_ball(frequency):
    V, T = icosphere(R, frequency)
    a, b, c, d = (V[T[:, i]] for i in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0
    assert vol.min() > 0
    # Drake agrees (its VolumeMesh's own volume, same convention).
    mesh = VolumeMesh([VolumeElement(*map(int, t)) for t in T], list(V))
    assert min(mesh.CalcTetrahedronVolume(e) for e in range(mesh.num_elements())) > 0
    # A closed surface: every edge in exactly two triangles, opposite ways.
    edges = {}
    for t in T[:, :3].tolist():
        for i in range(3):
            edges[t[i], t[(i + 1) % 3]] = edges.get((t[i], t[(i + 1) % 3]), 0) + 1
    assert all(n == 1 and edges.get((j, i)) == 1 for (i, j), n in edges.items())
    # The inscribed polyhedron's volume approaches the sphere's from below.
    sphere = 4.0 / 3.0 * math.pi * R ** 3
    assert 0 < 1.0 - vol.sum() / sphere < 2.5 / frequency ** 2


def test_the_triangles_are_even():
    V, T = icosphere(R, 14)
    a, b, c = (V[T[:, i]] for i in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    assert area.max() / area.min() < 2.0  # measured 1.84; Drake's 0.01 m mesh 2.10


def test_the_vertex_set_has_the_robots_symmetry():
    """Turns by 120 degrees about the vertical and mirrors through the
    wheels' vertical planes (wheels at 90, 210, 330 degrees) map the mesh's
    vertices onto its vertices; a face centre points straight down."""
    V, T = icosphere(R, 6)

    def maps_onto_itself(M):
        W = V @ M.T
        nearest = np.min(np.linalg.norm(W[:, None, :] - V[None, :, :], axis=2), axis=1)
        return nearest.max()

    for M in (rot_z(120), rot_z(240), mirror_through(90), mirror_through(210),
              mirror_through(330)):
        assert maps_onto_itself(M) < 1e-12
    # ... and not under a turn or mirror the robot does not have.
    assert maps_onto_itself(rot_z(30)) > 1e-3
    assert maps_onto_itself(mirror_through(0)) > 1e-3



@pytest.mark.parametrize("frequency", [6, 7, 14])
def test_straight_down_is_the_centre_of_an_icosahedron_face(frequency):
    """Below the ball lies the centre of one of the icosahedron's faces: a
    grid vertex (frequency a multiple of 3) or the centroid of a triangle."""
    V, T = icosphere(R, frequency)
    points = np.vstack([V[1:], V[T[:, :3]].mean(axis=1)])
    directions = points / np.linalg.norm(points, axis=1)[:, None]
    low = directions[np.argmin(directions[:, 2])]
    np.testing.assert_allclose(low, [0.0, 0.0, -1.0], atol=1e-12)


def test_it_is_deterministic_and_written_as_vtk():
    V1, T1 = icosphere(R, 4)
    V2, T2 = icosphere(R, 4)
    assert np.array_equal(V1, V2) and np.array_equal(T1, T2)
    text = vtk_text(V1, T1)
    assert text.startswith("# vtk DataFile Version 3.0")
    assert f"POINTS {len(V1)} double" in text and f"CELLS {len(T1)} {5 * len(T1)}" in text
    assert text.count("\n10\n") + text.endswith("10\n") >= 1


@pytest.mark.parametrize("frequency", [0, -1, 2.0, True])
def test_bad_frequencies_are_refused(frequency):
    with pytest.raises(ValueError, match="frequency"):
        icosphere(R, frequency)


@pytest.mark.parametrize("field, value, needle", [
    ("ball_mesh", "octahedron", "contact.ball_mesh"),
    ("ball_icosphere_frequency", 0, "contact.ball_icosphere_frequency"),
    ("ball_icosphere_frequency", 65, "contact.ball_icosphere_frequency")])
def test_config_refuses_unknown_meshes(field, value, needle):
    config = load_config()
    setattr(config.contact, field, value)
    with pytest.raises(ConfigError, match=needle):
        validate(config)


def test_the_icosphere_ball_meets_the_floor_with_a_patch_of_even_polygons():
    """The ball alone, sunk 1 mm: one hydroelastic patch, from the mesh
    (the rollers' sphere is filtered from the floor), with fewer polygons
    than Drake's 0.01 m mesh gives and the pressure that mesh gives."""
    results = {}
    for mesh in ("drake", "icosphere"):
        config = load_config()
        config.contact.ball_mesh = mesh
        config.contact.ball_icosphere_frequency = 14
        builder = DiagramBuilder()
        plant, scene_graph, ball = add_ball_alone(builder, config)
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(context), ball,
                              RigidTransform([0, 0, R - 0.001]))
        query = scene_graph.get_query_output_port().Eval(
            scene_graph.GetMyContextFromRoot(context))
        surfaces, points = query.ComputeContactSurfacesWithFallback(
            HydroelasticContactRepresentation.kPolygon)
        assert len(surfaces) == 1 and not points, mesh
        s = surfaces[0]
        mesh_W = s.poly_mesh_W()
        force = sum(s.poly_e_MN().EvaluateCartesian(f, mesh_W.element_centroid(f))
                    * mesh_W.area(f) for f in range(mesh_W.num_faces()))
        results[mesh] = (mesh_W.num_faces(), force)
    (n_drake, f_drake), (n_ico, f_ico) = results["drake"], results["icosphere"]
    assert n_ico < n_drake  # measured 22 against 37
    # A smooth sphere sunk 1 mm pushes back with pi E d^2 = 62.8 N.  Both
    # meshes' facets lie inside the sphere, so both push less (measured:
    # Drake's 52.0 N, the icosphere's 46.3 N; at rest under the robot they
    # sink 1.63 and 1.68 mm where the smooth sphere would sink 1.50).
    smooth = math.pi * 2e7 * 1e-6
    assert 0.7 * smooth < f_ico < f_drake < smooth


def test_the_floor_meets_the_mesh_and_the_rollers_the_sphere():
    """With the icosphere the ball has two collision geometries: the mesh,
    filtered from the robot's own, and the SDF's sphere, filtered from the
    floor; a settled robot's contacts are one patch and the rollers' points."""
    from ballbot_drake.model import build_plant_only
    from ballbot_drake.paths import REPO_ROOT
    from ballbot_drake.recovery import settled_state

    config = load_config(REPO_ROOT / "examples" / "ball_icosphere.yaml")
    assert (config.contact.ball_mesh, config.contact.ball_icosphere_frequency) == ("icosphere", 14)
    builder, model = build_plant_only(config)
    diagram = builder.Build()
    plant, scene_graph = model.plant, model.scene_graph
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), settled_state(config).q)
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    inspector = query.inspector()
    ball_ids = plant.GetCollisionGeometriesForBody(model.ball)
    names = {inspector.GetName(g).split("::")[-1]: g for g in ball_ids}
    assert set(names) == {"ball_collision", "ball_floor_mesh"}
    floor = plant.GetCollisionGeometriesForBody(plant.world_body())[0]
    assert inspector.CollisionFiltered(names["ball_collision"], floor)
    assert not inspector.CollisionFiltered(names["ball_floor_mesh"], floor)
    robot = [g for b in plant.GetBodyIndices(model.body.model_instance())
             if plant.get_body(b).name() != "ball"
             for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))]
    assert all(inspector.CollisionFiltered(names["ball_floor_mesh"], g) for g in robot)
    assert not all(inspector.CollisionFiltered(names["ball_collision"], g) for g in robot)
    surfaces, points = query.ComputeContactSurfacesWithFallback(
        HydroelasticContactRepresentation.kPolygon)
    assert len(surfaces) == 1 and surfaces[0].poly_mesh_W().num_faces() == 37  # Drake's: 52
    body_of = {g: plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name() for g in robot}
    assert points and all({p.id_A, p.id_B} & {names["ball_collision"]} for p in points)
    assert {body_of[p.id_B if p.id_A == names["ball_collision"] else p.id_A][5]
            for p in points} == {"0", "1", "2"}


def test_the_symmetry_fold_accepts_the_icosphere_whatever_the_drake_meshs_turn():
    from ballbot_drake.maps import symmetry_refusal

    config = load_config()
    config.contact.ball_mesh = "icosphere"
    config.contact.ball_mesh_diagonal_up = False  # turns Drake's mesh only
    assert symmetry_refusal(config, "lqr") is None
    config.contact.ball_mesh = "drake"
    assert "mesh" in symmetry_refusal(config, "lqr")
