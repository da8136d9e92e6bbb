"""The data package: poses, subjects, fixed topologies, the synthetic generator, and every
loader on small files written in exactly its layout."""

import json
from pathlib import Path

import h5py
import iep_geom
import numpy as np
import pytest
from conftest import SMALL

from iep_train.data.__main__ import main as data_main
from iep_train.data.bodies import (
    CACHE,
    TOPOLOGIES,
    Subject,
    SubjectRanges,
    Topology,
    build_topology,
    load_blend_shape,
    pose_bodies,
    reference_faces,
    rest_body,
    sample_subjects,
    topology,
)
from iep_train.data.layouts import DataSpec, training_set
from iep_train.data.loaders import (
    Dfaust,
    Faust,
    ObjFolder,
    PackedMeshes,
    SyntheticBodies,
    pack,
)
from iep_train.data.poses import JOINT_LIMITS, POSES, Pose, mirror, named_poses, random_pose
from iep_train.data.synth import KINDS, SynthConfig, generate, pose_family

# --- poses and subjects ---------------------------------------------------------------------


def test_the_library_has_thirty_named_poses_with_mirrored_sides() -> None:
    poses = named_poses()
    assert len(poses) == len(POSES) >= 30
    left, right = poses["lunge_left"], poses["lunge_right"]
    for bone, angles in left.angles.items():
        other = bone.replace(".L", ".R") if bone.endswith(".L") else bone.replace(".R", ".L")
        if bone.endswith((".L", ".R")):
            assert right.angles[other] == pytest.approx(angles)
        else:  # centre bones are mirrored
            assert right.angles[bone] == pytest.approx(mirror(angles))


def test_pose_parameters_are_rotations_of_known_bones() -> None:
    labels = ["root", "upperleg01.L", "upperleg01.R", "spine03"]
    params = Pose("p", {"upperleg01.L": (10.0, -30.0, 5.0)}).parameters(labels)
    assert params.shape == (4, 4, 4)
    r = params[1, :3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_array_equal(params[2], np.eye(4))
    with pytest.raises(ValueError, match="lacks"):
        Pose("p", {"wing.L": (0, 0, 0)}).parameters(labels)


def test_random_poses_are_seeded_and_within_limits() -> None:
    a = random_pose(np.random.default_rng(5), "r")
    assert a == random_pose(np.random.default_rng(5), "r")
    for bone, angles in a.angles.items():
        base = bone.removesuffix(".L").removesuffix(".R")
        low, high = JOINT_LIMITS[base]
        if bone.endswith(".R"):
            angles = mirror(angles)
        assert all(lo <= x <= hi for lo, x, hi in zip(low, angles, high, strict=True))


def test_subjects_are_seeded_and_within_ranges() -> None:
    ranges = SubjectRanges(height=(0.4, 0.45))
    subjects = sample_subjects(20, 3, ranges)
    assert subjects == sample_subjects(20, 3, ranges)
    assert subjects != sample_subjects(20, 4, ranges)
    assert all(0.4 <= s.height <= 0.45 for s in subjects)


# --- topologies -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["6890", "2500", "hand"])
def test_fixed_topologies_are_clean_and_weights_barycentric(name: str) -> None:
    t = topology(name)
    assert len(t.weights) == TOPOLOGIES[name].vertices
    np.testing.assert_allclose(t.weights.sum(axis=1), 1.0, atol=1e-5)
    assert t.weights.min() > -1e-4
    rest = t.map(pose_bodies(Subject(0.2, 0.7, 0.6, 0.3, 0.5, 0.5), [POSES[3]]))[0]
    report = iep_geom.validate(rest.astype(np.float32), t.faces)
    if name == "hand":  # open at the wrist, like MANO's: one piece, manifold, clean
        assert report["components"] == 1 and 0 < report["boundary_edges"] < 40
        assert not len(report["non_manifold_edges"]) and not len(report["degenerate_faces"])
    else:
        assert report["closed_manifold"]


@pytest.mark.parametrize("name", ["2500", "hand"])
def test_the_committed_topology_is_what_the_decimator_makes(name: str) -> None:
    """The same faces, and each vertex mapped to the same point of the rest body. Not the same
    triangle and weights: a point on an edge between two reference triangles belongs to either,
    and the closest-point search breaks such ties (and rounds) differently across library
    versions (here 15 of 2,500 vertices moved by up to 1.9 mm)."""
    built, committed = build_topology(name), topology(name)
    np.testing.assert_array_equal(built.faces, committed.faces)
    rest, faces = rest_body(), reference_faces()

    def points(t: Topology) -> np.ndarray:
        return np.einsum("vij,vi->vj", rest[faces[t.triangles]], t.weights)

    np.testing.assert_allclose(points(built), points(committed), atol=5e-3)


def test_the_cache_command_leaves_anny_s_model_and_kernels_in_the_project_cache(
    capsys: pytest.CaptureFixture[str],
) -> None:
    data_main(["cache"])
    assert "anny's cache is built" in capsys.readouterr().out
    assert list((CACHE / "anny").glob("v*/*.safetensors"))
    assert any((CACHE / "warp").rglob("*.o"))  # the CPU skinning kernel, compiled


def test_the_blend_shape_reader_gives_anny_s_own_tensors(tmp_path: Path) -> None:
    """Every 100th of anny's blend-shape files, in both precisions, equal bit for bit to what
    anny's own (slow) reader makes of them; a repeated index keeps its last line, as anny's
    does; a bad line is an error naming the file."""
    import gzip
    from types import SimpleNamespace

    import torch
    from anny.models.full_model import load_blend_shape as anny_s
    from anny.paths import get_anny_root_dir

    files = sorted(Path(get_anny_root_dir(), "data/mpfb2/targets").rglob("*.target.gz"))
    assert len(files) > 1000
    repeated = tmp_path / "repeated.target.gz"
    with gzip.open(repeated, "wt") as f:
        f.write("3 .5 -1.25 2\n0 1e-3 2 3\n3 4 5 -.119\n")
    world, count = SimpleNamespace(apply=lambda t: t * 0.1 + 1.0), 20_000  # ≥ the base mesh's
    for path in [*files[::100], repeated]:
        for dtype in (torch.float32, torch.float64):
            ours = load_blend_shape(path, count, world, dtype)
            assert torch.equal(ours, anny_s(path, count, world, dtype)), path
    assert load_blend_shape(repeated, 4, world, torch.float64)[3, 2] == -0.119 * 0.1 + 1.0
    bad = tmp_path / "bad.target.gz"
    with gzip.open(bad, "wt") as f:
        f.write("0 1 2 3\n9 1 2 3\n")
    with pytest.raises(ValueError, match=r"bad\.target\.gz: a vertex index outside 0\.\.3"):
        load_blend_shape(bad, 4, world, torch.float64)


def test_unknown_topology_is_named() -> None:
    with pytest.raises(FileNotFoundError, match="known: 6890, 2500"):
        topology("1000")


# --- the generator --------------------------------------------------------------------------


def held_out_families(root: Path) -> set[str]:
    """The pose families of a generated set's ``unseen_poses`` split."""
    truth = {m["file"]: m for m in json.loads((root / "ground_truth.json").read_text())["meshes"]}
    splits = json.loads((root / "dataset.json").read_text())["splits"]
    return {pose_family(truth[f]["pose"]) for f in splits["unseen_poses"]}


def test_generation_is_deterministic(synth_set: Path, tmp_path: Path) -> None:
    generate(tmp_path, SMALL)
    for name in ["dataset.json", "ground_truth.json"]:
        assert (tmp_path / name).read_text() == (synth_set / name).read_text()
    files = sorted(p.relative_to(synth_set) for p in (synth_set / "meshes").iterdir())
    assert len(files) == 3 * (len(POSES) + 2)
    for f in files:
        assert (tmp_path / f).read_bytes() == (synth_set / f).read_bytes()
    other = generate(tmp_path / "other", SynthConfig(**{**SMALL.__dict__, "seed": 12}))
    assert other["splits"] != json.loads((synth_set / "dataset.json").read_text())["splits"]
    # Another seed holds out other subjects but the same pose families, so that a model trained
    # on one set never saw another set's unseen poses.
    families = KINDS["body"].held_out
    assert held_out_families(synth_set) == held_out_families(tmp_path / "other") == families


def test_generated_meshes_are_clean_closed_manifolds(synth_set: Path) -> None:
    faces = topology("2500").faces
    for path in sorted((synth_set / "meshes").iterdir())[::7]:
        v, f = iep_geom.load_mesh(path)
        np.testing.assert_array_equal(f, faces)
        report = iep_geom.validate(v, f)
        assert report["closed_manifold"], (path, report)


def test_ground_truth_rebuilds_every_mesh(synth_set: Path) -> None:
    truth = json.loads((synth_set / "ground_truth.json").read_text())
    subjects = {
        s["id"]: Subject(**{k: v for k, v in s.items() if k != "id"}) for s in truth["subjects"]
    }
    poses = {
        p["name"]: Pose(p["name"], {b: tuple(a) for b, a in p["angles"].items()})
        for p in truth["poses"]
    }
    t = topology("2500")
    for mesh in truth["meshes"][::9]:
        rebuilt = t.map(pose_bodies(subjects[mesh["subject"]], [poses[mesh["pose"]]]))[0]
        v, _ = iep_geom.load_mesh(synth_set / mesh["file"])
        np.testing.assert_allclose(v, rebuilt, atol=1e-6)


def test_a_subject_keeps_its_rest_body_and_a_pose_its_rotations(synth_set: Path) -> None:
    truth = json.loads((synth_set / "ground_truth.json").read_text())
    labels = named_poses()
    by_subject: dict[int, set[str]] = {}
    for mesh in truth["meshes"]:
        by_subject.setdefault(mesh["subject"], set()).add(mesh["pose"])
    # The same subject in two poses: one phenotype record, so one rest-pose body.
    subject = next(s for s in truth["subjects"] if s["id"] == 0)
    rest = Subject(**{k: v for k, v in subject.items() if k != "id"})
    a, b = pose_bodies(rest, [Pose("rest"), Pose("rest")])
    np.testing.assert_array_equal(a, b)
    assert {"walk_left", "squat"} <= by_subject[0]
    # The same pose on two subjects: the same bone rotations, taken from the library.
    recorded = {p["name"]: p["angles"] for p in truth["poses"]}
    for name in ["walk_left", "squat"]:
        assert {b: tuple(a) for b, a in recorded[name].items()} == labels[name].angles
        assert all(name in poses for poses in by_subject.values())


def test_splits_hold_out_subjects_and_pose_families(synth_set: Path) -> None:
    dataset = json.loads((synth_set / "dataset.json").read_text())
    truth = {
        m["file"]: m for m in json.loads((synth_set / "ground_truth.json").read_text())["meshes"]
    }
    splits = dataset["splits"]
    every = [f for files in splits.values() for f in files]
    assert sorted(every) == sorted(truth) and len(set(every)) == len(every)
    train_subjects = {truth[f]["subject"] for f in splits["train"]}
    train_families = {pose_family(truth[f]["pose"]) for f in splits["train"]}
    assert all(truth[f]["subject"] not in train_subjects for f in splits["unseen_subjects"])
    assert all(pose_family(truth[f]["pose"]) not in train_families for f in splits["unseen_poses"])
    assert splits["unseen_subjects"] and splits["unseen_poses"] and splits["unseen_both"]
    assert (synth_set / "preview.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_synthetic_loader_reads_ground_truth_only_when_asked(synth_set: Path) -> None:
    train = SyntheticBodies(synth_set, "train")
    item = train[0]
    assert item["vertices"].shape == (2500, 3) and item["vertices"].dtype.is_floating_point
    assert item["subject"] == -1 and item["pose"] == ""
    labelled = SyntheticBodies(synth_set, "unseen_subjects", labels=True)
    for i in range(len(labelled)):
        name = labelled.names[i]
        assert name.startswith(f"meshes/s{labelled.subjects[i]:03d}_{labelled.poses[i]}")
    with pytest.raises(ValueError, match="no split 'valid'"):
        SyntheticBodies(synth_set, "valid")
    with pytest.raises(ValueError, match=r"dataset\.json"):
        SyntheticBodies(synth_set / "meshes")


# --- loaders of real layouts ----------------------------------------------------------------


def cube() -> tuple[np.ndarray, np.ndarray]:
    """A closed, outward-facing cube."""
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], np.float32)
    f = np.array(
        [
            [0, 1, 3],
            [0, 3, 2],
            [4, 6, 7],
            [4, 7, 5],
            [0, 4, 5],
            [0, 5, 1],
            [2, 3, 7],
            [2, 7, 6],
            [0, 2, 6],
            [0, 6, 4],
            [1, 5, 7],
            [1, 7, 3],
        ]
    )
    return v, f


def test_faust_layout(tmp_path: Path) -> None:
    v, f = cube()
    for i in [0, 1, 9, 10, 23]:
        iep_geom.save_mesh(tmp_path / f"tr_reg_{i:03d}.ply", v + i, f)
    (tmp_path / "notes.txt").write_text("not a mesh")
    faust = Faust(tmp_path)
    assert faust.subjects == [0, 0, 0, 1, 2] and faust.poses == ["0", "1", "9", "0", "3"]
    np.testing.assert_allclose(faust[4]["vertices"].numpy(), v + 23)
    np.testing.assert_array_equal(faust[4]["faces"].numpy(), f)


def test_faust_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"tr_reg_XXX\.ply"):
        Faust(tmp_path)
    v, f = cube()
    iep_geom.save_mesh(tmp_path / "tr_reg_000.ply", v, f)
    iep_geom.save_mesh(tmp_path / "tr_reg_001.ply", v, f[::-1])
    with pytest.raises(ValueError, match=r"tr_reg_001\.ply: mixed topologies"):
        Faust(tmp_path)


def test_invalid_meshes_are_refused(tmp_path: Path) -> None:
    v, f = cube()
    bad = np.concatenate([f, [[0, 0, 1]]])  # a degenerate face
    iep_geom.save_mesh(tmp_path / "hand.obj", v, bad)
    with pytest.raises(ValueError, match=r"hand\.obj: invalid mesh: 1 degenerate faces"):
        ObjFolder(tmp_path)


def write_dfaust(path: Path, sequences: dict[str, int]) -> dict[str, np.ndarray]:
    v, f = cube()
    rng = np.random.default_rng(0)
    data = {}
    with h5py.File(path, "w") as h5:
        h5["faces"] = f
        for key, frames in sequences.items():
            data[key] = (v[:, :, None] + rng.normal(0, 0.01, (8, 3, frames))).astype(np.float32)
            h5[key] = data[key]
    return data


def test_dfaust_layout_and_limp_frames(tmp_path: Path) -> None:
    data = write_dfaust(
        tmp_path / "registrations_f.hdf5", {"50004_jumping_jacks": 10, "50004_punching": 5}
    )
    write_dfaust(tmp_path / "registrations_m.hdf5", {"50002_running_on_spot": 8})
    every = Dfaust(tmp_path)
    assert len(every) == 23
    i = every.names.index("50004_punching/3")
    assert every.subjects[i] == 50004 and every.poses[i] == "punching/3"
    np.testing.assert_array_equal(every[i]["vertices"].numpy(), data["50004_punching"][:, :, 3])
    limp = Dfaust(tmp_path, frames="limp")
    assert len(limp) == 12
    assert [n for n in limp.names if n.startswith("50004_punching")] == [
        "50004_punching/0",
        "50004_punching/1",
        "50004_punching/3",
        "50004_punching/4",
    ]


def test_dfaust_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"registrations_m\.hdf5"):
        Dfaust(tmp_path)
    write_dfaust(tmp_path / "registrations_m.hdf5", {"jumping": 3})
    with pytest.raises(ValueError, match="<subject>_<sequence>"):
        Dfaust(tmp_path)
    with pytest.raises(ValueError, match="frames"):
        Dfaust(tmp_path, frames="some")


def test_obj_folder_with_mirroring(tmp_path: Path) -> None:
    v, f = cube()
    for i in range(3):
        iep_geom.save_mesh(tmp_path / f"left_hand_{i}.obj", v * (i + 1), f)
    plain, mirrored = ObjFolder(tmp_path), ObjFolder(tmp_path, mirror=True)
    assert len(plain) == 3 and plain.poses == ["left_hand_0", "left_hand_1", "left_hand_2"]
    item = mirrored[1]["vertices"].numpy()
    np.testing.assert_allclose(item[:, 0], -v[:, 0] * 2)
    np.testing.assert_array_equal(mirrored.faces, f[:, ::-1])
    # Reflected and re-wound, the cube still has outward normals: positive signed volume.
    tri = item[mirrored.faces]
    volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
    assert volume == pytest.approx(8.0)


# --- packed sets -----------------------------------------------------------------------------


def test_a_packed_set_holds_the_split_and_trains_like_the_folder(synth_set: Path, tmp_path) -> None:
    folder = SyntheticBodies(synth_set, "train")
    path = pack(folder, tmp_path / "train.npz")
    packed = training_set(DataSpec(path))
    assert packed.names == folder.names and len(packed) == len(folder)
    np.testing.assert_array_equal(packed.faces, folder.faces)
    for i in [0, len(folder) - 1]:
        np.testing.assert_array_equal(packed.vertices(i), folder.vertices(i))
    with pytest.raises(ValueError, match="training split without labels"):
        training_set(DataSpec(path), labels=True)


def test_a_bad_packed_file_is_named(tmp_path) -> None:
    np.savez(tmp_path / "other.npz", vertices=np.zeros((1, 3, 3)))
    with pytest.raises(ValueError, match=r"other\.npz: not a packed mesh set \(no faces, format"):
        PackedMeshes(tmp_path / "other.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(ValueError, match=r"text\.npz: not a packed mesh set"):
        PackedMeshes(tmp_path / "text.npz")
