//! GltfScene against closed forms, our own motion files, and the shared characters and animals.

use super::*;

/// A `.gltf` with its buffer in a `.bin` beside it: a strip of two quads along x (x = 0, 1,
/// 2; y = 0, 1) skinned to two joints (the root at the origin, its child at x = 1: each
/// vertex to the joint at or left of it, the middle ones half and half), and an animation
/// that turns the child a quarter about z from t = 0 to t = 1, linearly (or by `step`).
fn two_bone_strip(dir: &Path, interpolation: &str) -> PathBuf {
    let positions: [[f32; 3]; 6] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [2.0, 1.0, 0.0],
    ];
    let indices: [u16; 12] = [0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4];
    let row_joints = [[0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]];
    let joints: [[u8; 4]; 6] = [row_joints, row_joints].concat().try_into().unwrap();
    let row_weights = [
        [1.0, 0.0, 0.0, 0.0],
        [0.5, 0.5, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
    ];
    let weights: [[f32; 4]; 6] = [row_weights, row_weights].concat().try_into().unwrap();
    // Inverse bind matrices: the root's is the identity, the child's moves x = 1 to 0.
    let ibm: [[f32; 16]; 2] = [
        Mat4::IDENTITY.to_cols_array(),
        Mat4::from_translation(-Vec3::X).to_cols_array(),
    ];
    let (s, c) = std::f32::consts::FRAC_PI_4.sin_cos();
    let times: [f32; 2] = [0.0, 1.0];
    let rotations: [[f32; 4]; 2] = [[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, s, c]];
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut push = |bytes: &[u8]| {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{},"byteLength":{}}}"#,
            bin.len(),
            bytes.len()
        ));
        bin.extend_from_slice(bytes);
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    push(&f32s(positions.as_flattened()));
    push(
        &indices
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect::<Vec<u8>>(),
    );
    push(joints.as_flattened());
    push(&f32s(weights.as_flattened()));
    push(&f32s(ibm.as_flattened()));
    push(&f32s(&times));
    push(&f32s(rotations.as_flattened()));
    std::fs::write(dir.join("strip.bin"), &bin).unwrap();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0,2]}}],
        "nodes":[{{"children":[1]}},{{"translation":[1,0,0]}},{{"mesh":0,"skin":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"JOINTS_0":2,"WEIGHTS_0":3}},"indices":1}}]}}],
        "skins":[{{"joints":[0,1],"inverseBindMatrices":4}}],
        "animations":[{{"name":"bend","channels":[{{"sampler":0,"target":{{"node":1,"path":"rotation"}}}}],
          "samplers":[{{"input":5,"output":6,"interpolation":"{interpolation}"}}]}}],
        "buffers":[{{"uri":"strip.bin","byteLength":{}}}],
        "bufferViews":[{}],
        "accessors":[
          {{"bufferView":0,"componentType":5126,"count":6,"type":"VEC3","min":[0,0,0],"max":[2,1,0]}},
          {{"bufferView":1,"componentType":5123,"count":12,"type":"SCALAR"}},
          {{"bufferView":2,"componentType":5121,"count":6,"type":"VEC4"}},
          {{"bufferView":3,"componentType":5126,"count":6,"type":"VEC4"}},
          {{"bufferView":4,"componentType":5126,"count":2,"type":"MAT4"}},
          {{"bufferView":5,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[1]}},
          {{"bufferView":6,"componentType":5126,"count":2,"type":"VEC4"}}]}}"#,
        bin.len(),
        views.join(",")
    );
    let path = dir.join("strip.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn a_two_bone_strip_bends_at_its_joint() {
    let dir = tempfile::tempdir().unwrap();
    let scene = GltfScene::read(two_bone_strip(dir.path(), "LINEAR")).unwrap();
    assert_eq!(scene.clip_names(), ["bend"]);
    let rest = scene.rest();
    assert_eq!((rest.vertex_count(), rest.face_count()), (6, 4));
    assert_eq!(rest.positions()[2], Vec3::new(2.0, 0.0, 0.0));
    // At t = 1 the child has turned 90° about z at x = 1: the far end (2, 0) goes to
    // (1, 1), (2, 1) to (0, 1); the middle, half on each joint, to the mean of both.
    let bent = scene.posed(0, 1.0).unwrap();
    let p = bent.positions();
    assert!(p[2].distance(Vec3::new(1.0, 1.0, 0.0)) < 1e-5, "{}", p[2]);
    assert!(p[5].distance(Vec3::new(0.0, 1.0, 0.0)) < 1e-5, "{}", p[5]);
    assert!(p[4].distance(Vec3::new(0.5, 0.5, 0.0)) < 1e-5, "{}", p[4]); // (1, 1) and (0, 0)
    assert_eq!(p[0], Vec3::ZERO);
    // Half-way, a turn of 45° (slerp): the far end at 1 + (cos 45°, sin 45°).
    let half = scene.posed(0, 0.5).unwrap().positions()[2];
    let r = std::f32::consts::FRAC_1_SQRT_2;
    assert!(half.distance(Vec3::new(1.0 + r, r, 0.0)) < 1e-5, "{half}");
    // Past the last key, the last pose holds; the motion at 4 frames a second has 5.
    assert_eq!(scene.posed(0, 9.0).unwrap().positions()[2], p[2]);
    let motion = scene.motion(Some("bend"), Some(4.0)).unwrap();
    assert_eq!(motion.len(), 5);
    assert!(motion.frames()[2].positions()[2].distance(half) < 1e-5);
    // Its own rate: two keys a second apart.
    let own = scene.motion(None, None).unwrap();
    assert_eq!((own.len(), own.fps()), (2, Some(1.0)));
}

#[test]
fn a_step_sampler_holds_each_key_and_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = two_bone_strip(dir.path(), "STEP");
    let scene = GltfScene::read(&path).unwrap();
    assert_eq!(
        scene.posed(0, 0.99).unwrap().positions()[2],
        Vec3::new(2.0, 0.0, 0.0)
    );
    let error = scene.motion(Some("run"), None).unwrap_err().to_string();
    assert!(
        error.contains("strip.gltf") && error.contains("no animation \"run\""),
        "{error}"
    );
    std::fs::remove_file(dir.path().join("strip.bin")).unwrap();
    let error = GltfScene::read(&path).unwrap_err().to_string();
    assert!(error.contains("strip.bin"), "{error}");
    std::fs::write(&path, "{ not json").unwrap();
    let error = GltfScene::read(&path).unwrap_err().to_string();
    assert!(error.contains("strip.gltf: not glTF"), "{error}");
}

#[test]
fn our_own_motion_files_read_back_frame_for_frame() {
    let dir = tempfile::tempdir().unwrap();
    let sphere = crate::primitives::icosphere(2);
    let frames: Vec<Mesh> = (0..5)
        .map(|k| {
            let turn = Quat::from_rotation_z(0.3 * k as f32);
            let p = sphere
                .positions()
                .iter()
                .map(|&p| turn * p + Vec3::X * k as f32);
            sphere.with_positions(p.collect()).unwrap()
        })
        .collect();
    let names: Vec<String> = (0..5).map(|k| k.to_string()).collect();
    let path = dir.path().join("motion.glb");
    super::super::write_motion_glb(&path, &frames, &names, 12.0).unwrap();
    let motion = Sequence::open(path.to_str().unwrap()).unwrap();
    assert_eq!(motion.len(), 5);
    for (read, written) in motion.frames().iter().zip(&frames) {
        assert_eq!(read.faces(), written.faces());
        for (a, b) in read.positions().iter().zip(written.positions()) {
            assert!(a.distance(*b) < 1e-5);
        }
    }
    assert_eq!(
        crate::load_mesh(&path).unwrap().positions(),
        frames[0].positions()
    );
}

/// The rigged characters and animals of the shared data folder, against its README's
/// figures (measured there, with other tools): each rest mesh's welded vertices and
/// triangles (within 0.5 %), the characters' bind-pose heights (within 1 %), and every
/// first clip read through, frames of the rest mesh's topology.
#[test]
fn the_shared_characters_and_animals_read_as_their_readme_says() {
    let files = [
        (
            "characters/quaternius_platformer_Character.glb",
            1525,
            2908,
            Some(3.75),
        ),
        (
            "characters/quaternius_cyberpunk_Character.glb",
            3932,
            7520,
            Some(1.40),
        ),
        (
            "characters/quaternius_mech_Stan.glb",
            3185,
            6110,
            Some(6.46),
        ),
        (
            "characters/kenney_platformer_character.glb",
            310,
            550,
            Some(1.10),
        ),
        ("animals/quaternius_Horse.glb", 1093, 2182, None),
        ("animals/quaternius_Stag.glb", 1845, 3667, None),
        ("animals/quaternius_Alpaca.glb", 1032, 2060, None),
        ("animals/quaternius_ShibaInu.glb", 977, 1950, None),
        ("animals/khronos_Fox.glb", 290, 576, None),
    ];
    let near = |a: usize, b: usize| (a as f32 - b as f32).abs() <= 0.005 * b as f32;
    for (file, vertices, faces, height) in files {
        let Some(path) = crate::shared_data::shared_file(file) else {
            continue;
        };
        let scene = GltfScene::read(&path).unwrap();
        let rest = scene.rest();
        assert!(
            near(rest.vertex_count(), vertices),
            "{file}: {}",
            rest.vertex_count()
        );
        assert!(
            near(rest.face_count(), faces),
            "{file}: {}",
            rest.face_count()
        );
        if let Some(height) = height {
            let (lo, hi) = rest.bounding_box();
            assert!(
                ((hi.y - lo.y) / height - 1.0).abs() < 0.01,
                "{file}: {}",
                hi.y - lo.y
            );
        }
        let motion = scene.motion(None, None).unwrap();
        assert!(motion.len() >= 2, "{file}");
        for frame in motion.frames() {
            rest.same_topology(frame).unwrap();
        }
    }
}
