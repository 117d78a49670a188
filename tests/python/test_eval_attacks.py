"""The evaluation's attacks and metrics do what they say (issue 4).

These need only numpy and the evaluation's libraries (scripts/requirements-eval.txt),
not the built meshmark (tools/meshmark_eval imports meshmark only to run trials)."""
import os
import shutil
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))

for _lib in ("scipy", "trimesh", "pymeshlab", "igl", "fast_simplification", "pygltflib"):
    pytest.importorskip(_lib, reason=f"{_lib} is needed by the evaluation (scripts/requirements-eval.txt)")

from meshmark_eval import attacks as A  # noqa: E402
from meshmark_eval import metrics as M  # noqa: E402


def corpus():
    for c in (os.environ.get("MESHMARK_CORPUS"), os.path.join(ROOT, "..", "shared", "corpus")):
        if c and os.path.isfile(os.path.join(c, "manifest.json")):
            return c
    pytest.skip("test corpus not found (set MESHMARK_CORPUS)")


def load(rel):
    import trimesh

    m = trimesh.load(os.path.join(corpus(), rel), process=False, force="mesh")
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


@pytest.fixture(scope="module")
def dragon():
    return load("classic/correspondence/dragon.obj")   # closed, 10 002 vertices


@pytest.fixture(scope="module")
def bunny():
    return load("classic/npm/bunny_npm.obj")            # closed, 1 839 vertices


def umbrella_delta(V, F):
    """v - mean of neighbours, computed here independently of trimesh."""
    e = A.unique_edges(F)
    n = len(V)
    s = np.zeros_like(V)
    c = np.zeros(n)
    np.add.at(s, e[:, 0], V[e[:, 1]])
    np.add.at(s, e[:, 1], V[e[:, 0]])
    np.add.at(c, e[:, 0], 1)
    np.add.at(c, e[:, 1], 1)
    return V - s / c[:, None]


def canonical_faces(F):
    """Each face rotated so its smallest index comes first (orientation kept), as a set."""
    k = np.argmin(F, axis=1)
    idx = (np.arange(3)[None, :] + k[:, None]) % 3
    return {tuple(r) for r in np.take_along_axis(F, idx, axis=1)}


# --------------------------------------------------------------- determinism and input checks
@pytest.mark.parametrize("name", sorted(A.ATTACKS))
def test_every_attack_is_deterministic_for_a_seed(name, bunny):
    V, F = bunny
    a = A.ATTACKS[name]
    s = a.strengths[0]
    V1, F1 = a.fn(V, F, s, 7)
    V2, F2 = a.fn(V, F, s, 7)
    assert np.array_equal(V1, V2) and np.array_equal(F1, F2)
    assert np.all(np.isfinite(V1)) and F1.min() >= 0 and F1.max() < len(V1)
    assert not np.shares_memory(V1, V)


def test_random_attacks_depend_on_the_seed(bunny):
    V, F = bunny
    for fn, s in ((A.noise_gaussian, 1e-3), (A.similarity, 2.0), (A.reorder, 1), (A.crop_plane, 0.2)):
        assert not np.array_equal(fn(V, F, s, 1)[0], fn(V, F, s, 2)[0]), fn.__name__


def test_bad_input_is_named():
    V = np.zeros((3, 3))
    with pytest.raises(ValueError, match="face index out of range"):
        A.noise_gaussian(V, np.array([[0, 1, 3]]), 0.001, 0)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        A.reorder(np.zeros((4, 2)), np.array([[0, 1, 2]]), 1, 0)
    with pytest.raises(ValueError, match="non-finite"):
        A.quantize(np.array([[0, 0, 0], [1, np.nan, 0], [0, 1, 0]]), np.array([[0, 1, 2]]), 8)
    with pytest.raises(ValueError, match="bits"):
        A.quantize(np.eye(3), np.array([[0, 1, 2]]), 7.5)


# --------------------------------------------------------------- similarity, reordering
def test_similarity_preserves_shape_up_to_a_similarity(dragon):
    V, F = dragon
    rng = np.random.default_rng(0)
    i, j = rng.integers(len(V), size=(2, 2000))
    keep = i != j
    i, j = i[keep], j[keep]
    dbar = A.mean_centroid_distance(V)
    for scale in (0.1, 3.0, 10.0):
        V2, F2 = A.similarity(V, F, scale, 5)
        ratio = np.linalg.norm(V2[i] - V2[j], axis=1) / np.linalg.norm(V[i] - V[j], axis=1)
        assert np.allclose(ratio, scale, rtol=1e-9)
        assert np.array_equal(F2, F)
        # a rotation, not a reflection: the signed volume keeps its sign
        vol = lambda P: np.einsum("ij,ij->i", P[F[:, 0]], np.cross(P[F[:, 1]], P[F[:, 2]])).sum()
        assert np.sign(vol(V2)) == np.sign(vol(V))
        # translation within +-5 d-bar per axis (of the scaled, rotated centre)
        c2 = V2.mean(axis=0)
        assert np.linalg.norm(c2) <= scale * np.linalg.norm(V.mean(axis=0)) + 5 * np.sqrt(3) * dbar + 1e-9


def test_reorder_is_a_permutation_keeping_the_triangles(dragon):
    V, F = dragon
    V2, F2 = A.reorder(V, F, 1, 3)
    assert V2.shape == V.shape and F2.shape == F.shape
    index = {tuple(v): k for k, v in enumerate(V)}
    assert len(index) == len(V)                      # dragon has no duplicate positions
    perm = np.array([index[tuple(v)] for v in V2])
    assert sorted(perm) == list(range(len(V)))       # a permutation of the vertices
    assert not np.array_equal(perm, np.arange(len(V)))
    assert canonical_faces(perm[F2]) == canonical_faces(F)   # same oriented triangles
    assert not np.array_equal(perm[F2], F)


# --------------------------------------------------------------- noise
def test_gaussian_noise_has_the_requested_sigma(dragon):
    V, F = dragon
    diag = A.bbox_diagonal(V)
    for s in (0.0002, 0.0012):
        V2, F2 = A.noise_gaussian(V, F, s, 11)
        d = (V2 - V).ravel()
        assert abs(d.std() / (s * diag) - 1) < 0.02      # 30 006 samples: ~0.4 % standard error
        assert abs(d.mean()) < 0.02 * s * diag
        assert np.array_equal(F2, F)


def test_uniform_noise_has_the_benchmark_amplitude(dragon):
    V, F = dragon
    dbar = A.mean_centroid_distance(V)
    for a in (0.0005, 0.005):
        d = (A.noise_uniform(V, F, a, 4)[0] - V).ravel()
        assert np.abs(d).max() <= a * dbar * (1 + 1e-12)
        assert np.abs(d).max() > 0.999 * a * dbar
        assert abs(d.std() / (a * dbar / np.sqrt(3)) - 1) < 0.02


# --------------------------------------------------------------- smoothing
def test_laplacian_step_removes_the_requested_fraction_of_the_differential_coordinates(dragon):
    V, F = dragon
    delta = umbrella_delta(V, F)
    for s in (0.05, 0.4):
        V2, _ = A.smooth_laplacian(V, F, s)
        assert np.allclose(V2, V - s * delta, rtol=0, atol=1e-12 * A.bbox_diagonal(V))


def test_umbrella_smoothing_iterates_lambda_003(bunny):
    V, F = bunny
    P = V.copy()
    for _ in range(10):
        P = P - 0.03 * umbrella_delta(P, F)
    V2, _ = A.smooth_umbrella(V, F, 10)
    assert np.allclose(V2, P, rtol=0, atol=1e-12 * A.bbox_diagonal(V))
    rough = lambda X: np.linalg.norm(umbrella_delta(X, F), axis=1).mean()
    assert rough(A.smooth_umbrella(V, F, 50)[0]) < rough(V2) < rough(V)


# --------------------------------------------------------------- simplification
@pytest.mark.parametrize("r", [0.05, 0.10, 0.25])
def test_qem_simplification_removes_the_requested_fraction_of_vertices(dragon, r):
    V, F = dragon
    V2, F2 = A.simplify_qem(V, F, r)
    removed = 1 - len(V2) / len(V)
    assert abs(removed - r) <= 0.005
    assert len(np.unique(F2)) == len(V2)                     # no unreferenced vertices
    assert M.distortion(V, F, V2, F2, n_samples=5000).mrms_pct < 0.1   # the shape stays


@pytest.mark.parametrize("r", [0.1, 0.5, 0.7])
def test_benchmark_simplification_removes_the_requested_ratio_of_edges(dragon, r):
    V, F = dragon
    V2, F2 = A.simplify_benchmark(V, F, r)
    e0, e1 = len(A.unique_edges(F)), len(A.unique_edges(F2))
    assert abs((1 - e1 / e0) - r) <= 0.01
    assert M.distortion(V, F, V2, F2, n_samples=5000).mrms_pct < 0.5


# --------------------------------------------------------------- cropping
@pytest.mark.parametrize("r", [0.1, 0.25, 0.4])
def test_crop_removes_the_requested_fraction_of_surface_by_a_plane(dragon, r):
    V, F = dragon
    area = A.face_areas(V, F)
    for seed, direction in ((1, None), (2, (0, 0, 1)), (3, (-1, 0, 0))):
        V2, F2, old = A.crop_plane_map(V, F, r, seed, direction)
        assert np.array_equal(V2, V[old])
        removed = 1 - A.face_areas(V2, F2).sum() / area.sum()
        assert abs(removed - r) <= area.max() / area.sum() + 1e-12
        # a plane cut: every removed face lies above every kept face along the direction
        d = A._random_unit(A.rng_of(seed)) if direction is None else np.asarray(direction, float)
        kept = {tuple(sorted(f)) for f in old[F2]}
        is_kept = np.array([tuple(sorted(f)) in kept for f in F])
        h = V[F].mean(axis=1) @ d
        assert h[~is_kept].min() >= h[is_kept].max()


# --------------------------------------------------------------- quantization, Draco
@pytest.mark.parametrize("bits", [7, 10, 14])
def test_quantization_has_at_most_2_to_the_R_levels_per_axis(dragon, bits):
    V, F = dragon
    V2, _ = A.quantize(V, F, bits)
    span = V.max(axis=0) - V.min(axis=0)
    for k in range(3):
        assert len(np.unique(V2[:, k])) <= 2 ** bits
        assert np.abs(V2[:, k] - V[:, k]).max() <= span[k] / (2 * (2 ** bits - 1)) * (1 + 1e-9)
    if bits == 7:
        assert all(len(np.unique(V2[:, k])) > 64 for k in range(3))   # the levels are used


def _draco_checks(V, F, V2, F2, bits):
    assert 0.9 * len(V) <= len(V2) <= len(V)
    assert len(F2) >= 0.99 * len(F) and F2.max() < len(V2)
    from scipy.spatial import cKDTree

    step = (V.max(axis=0) - V.min(axis=0)).max() / (2 ** bits - 1)
    d, _ = cKDTree(V).query(V2)
    assert d.max() <= np.sqrt(3) * step            # every decoded point is a quantized original


@pytest.mark.parametrize("bits", [8, 11, 14])
def test_draco_round_trip_decodes_with_sane_vertex_count(dragon, bits):
    pytest.importorskip("DracoPy")
    V, F = dragon
    V2, F2 = A.draco(V, F, bits)
    _draco_checks(V, F, V2, F2, bits)
    assert not np.allclose(V2[:100], V[:100], atol=1e-2 * A.bbox_diagonal(V))   # Draco reorders


def test_draco_cli_round_trip():
    if not (shutil.which("draco_encoder") and shutil.which("draco_decoder")):
        pytest.skip("Debian's draco CLIs are not installed")
    V, F = load("classic/npm/bunny_npm.obj")
    V2, F2 = A.draco_cli(V, F, 11)
    _draco_checks(V, F, V2, F2, 11)


# --------------------------------------------------------------- ARAP
@pytest.mark.parametrize("kind", ["bend", "twist"])
def test_arap_keeps_handles_and_is_nearly_rigid(dragon, kind):
    V, F = dragon
    setup = (A.bend_setup if kind == "bend" else A.twist_setup)(V, F, 30, 2)
    U = A.arap_deform(V, F, setup.handles, setup.targets)
    assert np.array_equal(U[setup.handles], setup.targets)
    moved = np.linalg.norm(U[setup.moved] - V[setup.moved], axis=1)
    assert moved.mean() > 0.01 * A.bbox_diagonal(V)                  # it did pose the model
    free = np.setdiff1d(np.arange(len(V)), setup.handles)
    assert np.linalg.norm(U[free] - V[free], axis=1).max() > 0        # and the rest followed
    e = A.unique_edges(F)
    ratio = np.linalg.norm(U[e[:, 0]] - U[e[:, 1]], axis=1) / np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
    assert abs(np.median(ratio) - 1) < 0.01 and np.quantile(np.abs(ratio - 1), 0.95) < 0.15
    V2, F2 = (A.arap_bend if kind == "bend" else A.arap_twist)(V, F, 30, 2)
    assert np.array_equal(V2, U) and np.array_equal(F2, F)


# --------------------------------------------------------------- re-posing
def test_pose_transfer_of_a_rigid_motion_is_that_motion(bunny):
    V, F = bunny
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("xyz", [20, -35, 70], degrees=True).as_matrix()
    t = np.array([0.3, -1.0, 2.0])
    marked = A.noise_gaussian(V, F, 0.001, 1)[0]
    out, _ = A.pose_transfer(marked, F, 1.0, source=V, target=V @ R.T + t)
    assert np.allclose(out, marked @ R.T + t, atol=1e-9 * A.bbox_diagonal(V))
    same, _ = A.pose_transfer(marked, F, 1.0, source=V, target=V)
    assert np.allclose(same, marked, atol=1e-12)


def test_pose_transfer_between_corpus_poses_carries_the_mark():
    V0, F = load("poses/llorz_cat0.off")
    V1, F1 = load("poses/llorz_cat1.off")
    assert np.array_equal(F, F1)
    marked = A.noise_gaussian(V0, F, 0.0005, 3)[0]
    out, _ = A.pose_transfer(marked, F, 1.0, source=V0, target=V1)
    # the carried displacement has the mark's size, and the pose is the target's
    assert np.allclose(np.linalg.norm(out - V1, axis=1), np.linalg.norm(marked - V0, axis=1), rtol=1e-9)
    assert np.abs(out - V1).max() < 0.01 * A.bbox_diagonal(V1) < np.abs(V1 - V0).max()


def test_skinned_character_is_reposed_by_its_animation():
    m = A.load_skinned(os.path.join(corpus(), "skinned/CesiumMan.glb"))
    assert len(m.V) == 3273 and len(m.F) == 4672
    assert np.allclose(m.weights.sum(axis=1), 1)
    w = m.welded()
    assert len(w.V) < len(m.V) and len(w.F) == len(m.F)
    a, b = w.posed(None, 0, 0.25 * w.durations[0]), w.posed(None, 0, 0.75 * w.durations[0])
    diag = A.bbox_diagonal(w.V)
    assert np.abs(a - b).max() > 0.05 * diag           # two different poses
    e = A.unique_edges(w.F)
    for P in (a, b):                                   # skinning bends, it does not tear
        ratio = np.linalg.norm(P[e[:, 0]] - P[e[:, 1]], axis=1) / np.linalg.norm(w.V[e[:, 0]] - w.V[e[:, 1]], axis=1)
        assert abs(np.median(ratio) / np.median(ratio[ratio > 0]) - 1) < 1e-9 and np.quantile(ratio, 0.9) < 1.5 * np.median(ratio)
    # the attack skins the marked copy: a displacement is carried by the local transform (linear in P)
    d = np.zeros_like(w.V)
    d[0] = 1e-3 * diag
    Pd, _ = A.skin_pose(w.V + d, w.F, 0.5, model=w)
    P0, _ = A.skin_pose(w.V, w.F, 0.5, model=w)
    moved = np.linalg.norm(Pd - P0, axis=1)
    assert moved[1:].max() == 0 and moved[0] > 0


def test_skinned_positions_write_back_into_the_glb():
    path = os.path.join(corpus(), "skinned/CesiumMan.glb")
    m = A.load_skinned(path)
    P = m.posed(None, 0, 0.5 * m.durations[0])
    glb = m.to_glb(P)
    back = A.load_skinned(glb)
    assert np.allclose(back.V, P, rtol=0, atol=1e-6 * A.bbox_diagonal(P))    # float32 storage
    assert np.array_equal(back.F, m.F) and np.array_equal(back.joints, m.joints)
    assert back.durations == m.durations                                     # skin and animation kept
    with open(path, "rb") as fh:
        assert np.array_equal(A.load_skinned(fh.read()).V, m.V)
    with pytest.raises(ValueError, match="unwelded"):
        m.welded().to_glb(m.welded().V)


def test_skinned_file_without_skin_is_named():
    with pytest.raises(ValueError, match="no skinned triangle"):
        A.load_skinned(os.path.join(corpus(), "classic/threedscans/tennyson_10k.glb"))


# --------------------------------------------------------------- subdivision, remeshing
def test_midpoint_subdivision_keeps_the_surface(bunny):
    V, F = bunny
    V2, F2 = A.subdivide_midpoint(V, F, 1)
    assert len(F2) == 4 * len(F) and len(V2) == len(V) + len(A.unique_edges(F))
    assert M.distortion(V, F, V2, F2, n_samples=3000).hausdorff_pct < 1e-9


def test_loop_subdivision_splits_every_face(bunny):
    V, F = bunny
    V2, F2 = A.subdivide_loop(V, F, 1)
    assert len(F2) == 4 * len(F) and len(V2) == len(V) + len(A.unique_edges(F))
    assert 0 < M.distortion(V, F, V2, F2, n_samples=3000).mrms_pct < 0.5


def test_isotropic_remeshing_reaches_the_target_edge_length(dragon):
    from scipy.spatial import cKDTree

    V, F = dragon
    L = A.mean_edge_length(V, F)
    for s, mrms in ((1.0, 0.25), (1.5, 0.5)):
        V2, F2 = A.remesh_isotropic(V, F, s)
        assert 0.85 < A.mean_edge_length(V2, F2) / (s * L) < 1.1
        d, _ = cKDTree(V).query(V2)
        assert np.mean(d > 1e-6 * A.bbox_diagonal(V)) > 0.8         # a new sampling of the surface
        assert M.distortion(V, F, V2, F2, n_samples=5000).mrms_pct < mrms
    assert len(V2) < 0.6 * len(V)


# --------------------------------------------------------------- metrics
def test_psnr_follows_the_papers_definition(bunny):
    V, F = bunny
    assert M.psnr(V, V) == float("inf")
    d = np.zeros_like(V)
    d[:, 0] = 1e-4 * A.bbox_diagonal(V)          # RMSE = 1e-4 diag -> 80 dB
    assert M.psnr(V, V + d) == pytest.approx(80.0, abs=1e-9)
    with pytest.raises(ValueError, match="shape"):
        M.psnr(V, V[:-1])


def test_mrms_and_hausdorff_of_a_scaled_sphere():
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=5)
    V, F = np.asarray(s.vertices), np.asarray(s.faces)
    d = M.distortion(V, F, 1.05 * V, F, n_samples=20000)
    diag = A.bbox_diagonal(V)
    assert d.mrms_pct == pytest.approx(100 * 0.05 / diag, rel=0.03)     # every point 0.05 away
    assert d.hausdorff_pct == pytest.approx(100 * 0.05 / diag, rel=0.03)
    assert d.psnr == pytest.approx(20 * np.log10(diag / 0.05))
    z = M.distortion(V, F, V, F, n_samples=2000)
    assert z.mrms_pct < 1e-9 and z.hausdorff_pct < 1e-9
    # one-sided: a cropped copy is at distance 0 from the whole, not the reverse
    V2, F2 = A.crop_plane(V, F, 0.3, direction=(0, 0, 1))
    assert M.one_sided(V2, F2, V, F, 2000).max() < 1e-9
    assert M.distortion(V, F, V2, F2, n_samples=5000).hausdorff_pct > 10


# --------------------------------------------------------------- the runner's command line
def test_runner_rejects_bad_arguments_with_a_message(tmp_path, capsys):
    from meshmark_eval import run as R
    with pytest.raises(SystemExit) as e:
        R.main(["--quick"])                                   # --out is required
    assert e.value.code == 2 and "--out" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        R.main(["--quick", "--full", "--out", str(tmp_path)])
    assert e.value.code == 2
    f = tmp_path / "a-file"
    f.write_text("x")
    with pytest.raises(SystemExit) as e:
        R.main(["--quick", "--out", str(f)])
    assert e.value.code == 2 and "not a directory" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        R.main(["--quick", "--out", str(tmp_path / "o"), "--jobs", "0"])
    assert e.value.code == 2 and "--jobs" in capsys.readouterr().err
    out = tmp_path / "out"
    assert R.main(["--quick", "--out", str(out), "--model", "no/such/model.obj"]) == 2
    assert "no/such/model.obj" in capsys.readouterr().err
    assert not out.exists()                                   # nothing written
    assert R.main(["--quick", "--out", str(out), "--corpus", str(tmp_path)]) == 2
    assert "corpus" in capsys.readouterr().err and not out.exists()
    with pytest.raises(SystemExit) as e:
        R.main(["--quick", "--out", str(out), "--attack", "no_such_attack"])
    assert e.value.code == 2 and "no_such_attack" in capsys.readouterr().err and not out.exists()
    with pytest.raises(SystemExit) as e:                      # known, but not in the quick plan
        R.main(["--quick", "--out", str(out), "--attack", "subdivide_midpoint"])
    assert e.value.code == 2 and "quick plan" in capsys.readouterr().err and not out.exists()


def test_derived_seeds_are_stable_and_distinct():
    from meshmark_eval import run as R
    a = R.derive_seed(2026, "dragon", "noise_gaussian", 0.0002, 0)
    assert a == R.derive_seed(2026, "dragon", "noise_gaussian", 0.0002, 0) and 0 < a < 2 ** 63
    others = {R.derive_seed(2026, "dragon", "noise_gaussian", 0.0004, 0), R.derive_seed(2027, "dragon", "noise_gaussian", 0.0002, 0),
              R.derive_seed(2026, "horse", "noise_gaussian", 0.0002, 0), R.derive_seed(2026, "dragon", "noise_gaussian", 0.0002, 1)}
    assert a not in others and len(others) == 4


def test_bit_accounting_counts_windows_read_without_a_matched_patch():
    """The detector reads a bit in its window wherever the registration places it, also for a
    patch the matching missed (found_patch -1, located True): that bit is not lost. Lost bits are
    the unlocated + unread + wrong ones, BER x bits (they were counted by found_patch before)."""
    from types import SimpleNamespace as NS

    from meshmark_eval import run as R
    h = 0.02
    record = NS(params=NS(h=h), patches=[{"salient": 10.0, "salient_marked": 10.0 * (1 + h * b)} for b in (1, 0, 1, 0, 1)])
    per = [  # record index, found patch, located, bit read, expected, relative change
        (0, 3, True, "1", "1", h),        # matched and read right
        (1, -1, True, "0", "0", 0.0),     # matching missed it, the registered window reads it right
        (2, -1, True, "0", "1", 0.0),     # registered window, read wrong (drift 1 h)
        (3, 5, True, "?", "0", 0.05),     # located, outside every band (drift 2.5 h)
        (4, -1, False, "?", "1", 0.0),    # not located: lost
    ]
    pp = [{"index": i, "found_patch": f, "located": loc, "bit": b, "expected": e, "relative_change": c}
          for i, f, loc, b, e, c in per]
    report = NS(per_patch=pp, ber=3 / 5)
    t = R.Trial("m", "a", "f", 0, "", 0, 1)
    R._diagnose(t, report, record)
    assert (t.unmatched, t.unlocated, t.unread, t.wrong) == (3, 1, 1, 1)
    assert t.unlocated + t.unread + t.wrong == round(report.ber * len(pp))
    assert t.drift_h == pytest.approx(0.5)                 # median over the 4 located windows: 0, 0, 1, 2.5
    # a core without per-patch 'located' (before the windows): located means matched
    for p in pp:
        del p["located"]
    t2 = R.Trial("m", "a", "f", 0, "", 0, 1)
    R._diagnose(t2, report, record)
    assert (t2.unmatched, t2.unlocated) == (3, 3)


def test_strain_measures_how_far_an_attack_is_from_an_isometry():
    """Trial.strain_p95 / window_strain: nothing for a similarity (the median edge ratio
    takes out the scale), the stretch inside a window that a one-sided stretch reaches,
    and NaN where the faces changed."""
    from types import SimpleNamespace as NS

    from meshmark_eval import run as R
    n = 21
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    V = np.c_[x.ravel(), y.ravel(), np.zeros(n * n)]
    q = np.arange(n * n).reshape(n, n)
    a, b, c, d = q[:-1, :-1].ravel(), q[:-1, 1:].ravel(), q[1:, :-1].ravel(), q[1:, 1:].ravel()
    F = np.r_[np.c_[a, b, d], np.c_[a, d, c]]
    left = int(q[n // 2, 2])      # x = 0.1
    right = int(q[n // 2, -3])    # x = 0.9
    record = NS(patches=[{"centre_vertex": left, "radius": 0.15}, {"centre_vertex": right, "radius": 0.15}])
    s = R._Strain(V, F, record)

    t = R.Trial("m", "similarity", "f", 0, "", 0, 1)
    Rz = np.array([[0.6, -0.8, 0], [0.8, 0.6, 0], [0, 0, 1.0]])
    s.apply(t, 3.0 * V @ Rz.T + 5.0, F)
    assert t.strain_p95 == pytest.approx(0, abs=1e-12) and t.window_strain == pytest.approx(0, abs=1e-12)

    # the right half stretched by 10 % along x: the left window keeps its lengths, the right one does not
    W = V.copy()
    W[:, 0] = np.where(V[:, 0] > 0.5, 0.5 + 1.1 * (V[:, 0] - 0.5), V[:, 0])
    t = R.Trial("m", "arap_bend", "f", 0, "", 0, 1)
    s.apply(t, W, F)
    # in the right window: horizontal edges +10 %, vertical 0 %, diagonals +5.1 %
    assert 0.04 < t.window_strain < 0.06, t.window_strain
    assert t.strain_p95 == pytest.approx(0.1, rel=1e-6)
    only_left = R._Strain(V, F, NS(patches=[{"centre_vertex": left, "radius": 0.15}]))
    t = R.Trial("m", "arap_bend", "f", 0, "", 0, 1)
    only_left.apply(t, W, F)
    assert t.window_strain == pytest.approx(0, abs=1e-12)

    t = R.Trial("m", "reorder", "f", 0, "", 0, 1)
    s.apply(t, V, F[::-1])
    assert np.isnan(t.strain_p95) and np.isnan(t.window_strain)


def test_a_gltf_with_an_external_buffer_becomes_the_same_asset_as_glb():
    import trimesh

    path = os.path.join(corpus(), "game/kenney_craft_speederD/craft_speederD.gltf")
    glb = A.glb_bytes(path)
    assert glb[:4] == b"glTF"
    a = trimesh.load(path, process=False, force="mesh")
    b = trimesh.load(trimesh.util.wrap_as_stream(glb), file_type="glb", process=False, force="mesh")
    assert np.array_equal(np.asarray(a.faces), np.asarray(b.faces))
    assert np.allclose(np.asarray(a.vertices), np.asarray(b.vertices))
