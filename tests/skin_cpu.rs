//! CPU skinning properties on synthetic rigs built here: LBS and DQS agree for single
//! influences, rigid DQS keeps edge lengths, two-phase DQS reproduces scaled joints, normals
//! stay perpendicular to the skinned surface, the candy-wrapper twist keeps its volume under
//! DQS and collapses under LBS, and the scene poser's rules (unskinned nodes, mirrored
//! winding, default scene, buffer reuse).

mod support;

use glam::{Mat3, Mat4, Quat, Vec3};
use rigblend::anim::{FramePose, PaletteEntry};
use rigblend::math::DualQuat;
use rigblend::scene::{
    Influences, Mesh, MorphTarget, Node, Primitive, Rig, Scene, Skin, Topology, Trs,
};
use rigblend::skin::{Deform, PreparedInfluences, ScenePoser, SkinError, SkinJob, SkinningMethod};

/// A palette entry for `T · R · S` built from its known factors (not by decomposition), so
/// the tests do not depend on the animation module's polar split.
fn entry_trs(translation: Vec3, rotation: Quat, scale: Vec3) -> PaletteEntry {
    PaletteEntry {
        matrix: Mat4::from_scale_rotation_translation(scale, rotation, translation),
        rigid: DualQuat::from_rotation_translation(rotation, translation),
        scale_shear: Mat3::from_diagonal(scale),
    }
}

fn rigid(translation: Vec3, rotation: Quat) -> PaletteEntry {
    entry_trs(translation, rotation, Vec3::ONE)
}

/// A deterministic pseudo-random stream (xorshift), so the tests need no RNG crate.
struct Stream(u64);
impl Stream {
    fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 40) as f32) / ((1u64 << 24) as f32)
    }
    fn signed(&mut self) -> f32 {
        self.next_f32() * 2.0 - 1.0
    }
    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.signed(), self.signed(), self.signed())
    }
    fn rotation(&mut self) -> Quat {
        let axis = self.vec3().normalize_or(Vec3::Y);
        Quat::from_axis_angle(axis, self.signed() * 3.1)
    }
}

/// A cylinder along +X from 0 to `length` with `rings × segments` vertices, radial normals.
struct Cylinder {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    rings: usize,
    segments: usize,
}

impl Cylinder {
    fn new(length: f32, radius: f32, rings: usize, segments: usize) -> Self {
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        for i in 0..rings {
            let x = length * i as f32 / (rings - 1) as f32;
            for j in 0..segments {
                let a = std::f32::consts::TAU * j as f32 / segments as f32;
                let radial = Vec3::new(0.0, a.cos(), a.sin());
                positions.push(Vec3::new(x, 0.0, 0.0) + radial * radius);
                normals.push(radial);
            }
        }
        Self {
            positions,
            normals,
            rings,
            segments,
        }
    }

    fn index(&self, ring: usize, segment: usize) -> usize {
        ring * self.segments + segment % self.segments
    }

    /// Influences on joints 0 and 1: joint 1's weight ramps linearly from 0 at `x0` to 1 at
    /// `x1`.
    fn two_joint_ramp(&self, x0: f32, x1: f32) -> Influences {
        let mut influences = Influences {
            count: 4,
            ..Default::default()
        };
        for p in &self.positions {
            let w1 = ((p.x - x0) / (x1 - x0)).clamp(0.0, 1.0);
            let mut joints = [0u16; 8];
            let mut weights = [0f32; 8];
            joints[1] = 1;
            weights[0] = 1.0 - w1;
            weights[1] = w1;
            influences.joints.push(joints);
            influences.weights.push(weights);
        }
        influences
    }
}

fn skin(
    positions: &[Vec3],
    normals: &[Vec3],
    influences: &Influences,
    palette: &[PaletteEntry],
    method: SkinningMethod,
) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut out_p = vec![Vec3::ZERO; positions.len()];
    let mut out_n = vec![Vec3::ZERO; positions.len()];
    SkinJob {
        out_tangents: None,
        tangents: None,
        positions,
        normals: Some(normals),
        targets: &[],
        morph_weights: &[],
        deform: Deform::Skinned {
            influences,
            palette,
            method,
        },
        out_positions: &mut out_p,
        out_normals: Some(&mut out_n),
    }
    .run()
    .expect("valid skinning job");
    (out_p, out_n)
}

/// Shoelace area of a ring's polygon projected on the YZ plane.
fn ring_area(positions: &[Vec3], cylinder: &Cylinder, ring: usize) -> f32 {
    let mut twice = 0.0;
    for j in 0..cylinder.segments {
        let a = positions[cylinder.index(ring, j)];
        let b = positions[cylinder.index(ring, j + 1)];
        twice += a.y * b.z - b.y * a.z;
    }
    (twice * 0.5).abs()
}

#[test]
fn lbs_equals_dqs_for_single_influences() {
    let mut rng = Stream(0x5eed);
    let palette: Vec<PaletteEntry> = (0..6)
        .map(|_| {
            let scale = Vec3::new(
                0.5 + rng.next_f32(),
                0.5 + rng.next_f32(),
                0.5 + rng.next_f32(),
            );
            entry_trs(rng.vec3() * 3.0, rng.rotation(), scale)
        })
        .collect();
    let n = 200;
    let positions: Vec<Vec3> = (0..n).map(|_| rng.vec3()).collect();
    let normals: Vec<Vec3> = (0..n).map(|_| rng.vec3().normalize()).collect();
    let mut influences = Influences {
        count: 8,
        ..Default::default()
    };
    for v in 0..n {
        let mut joints = [0u16; 8];
        let mut weights = [0f32; 8];
        // One nonzero slot, at a varying slot position and with a weight that is not 1, to
        // exercise renormalisation as well.
        let slot = v % 8;
        joints[slot] = (v % palette.len()) as u16;
        weights[slot] = 0.25 + rng.next_f32();
        influences.joints.push(joints);
        influences.weights.push(weights);
    }
    let (lp, ln) = skin(
        &positions,
        &normals,
        &influences,
        &palette,
        SkinningMethod::Lbs,
    );
    let (dp, dn) = skin(
        &positions,
        &normals,
        &influences,
        &palette,
        SkinningMethod::Dqs,
    );
    for v in 0..n {
        assert!(
            (lp[v] - dp[v]).length() < 2e-5,
            "vertex {v}: LBS {} vs DQS {}",
            lp[v],
            dp[v]
        );
        assert!(
            (ln[v] - dn[v]).length() < 2e-5,
            "normal {v}: LBS {} vs DQS {}",
            ln[v],
            dn[v]
        );
    }
}

#[test]
fn rigid_dqs_preserves_edge_lengths_of_a_single_joint_mesh() {
    let cylinder = Cylinder::new(2.0, 0.5, 9, 16);
    let influences = cylinder.two_joint_ramp(-2.0, -1.0); // every vertex on joint 1 only
    let palette = [
        rigid(Vec3::ZERO, Quat::IDENTITY),
        rigid(
            Vec3::new(0.3, -2.0, 4.0),
            Quat::from_axis_angle(Vec3::new(1.0, 1.0, 0.2).normalize(), 2.4),
        ),
    ];
    let (posed, _) = skin(
        &cylinder.positions,
        &cylinder.normals,
        &influences,
        &palette,
        SkinningMethod::Dqs,
    );
    let mut edges = 0;
    for i in 0..cylinder.rings {
        for j in 0..cylinder.segments {
            let a = cylinder.index(i, j);
            let mut neighbours = vec![cylinder.index(i, j + 1)];
            if i + 1 < cylinder.rings {
                neighbours.push(cylinder.index(i + 1, j));
            }
            for b in neighbours {
                let rest = cylinder.positions[a].distance(cylinder.positions[b]);
                let now = posed[a].distance(posed[b]);
                assert!(
                    (rest - now).abs() < 1e-5 * rest.max(1.0),
                    "edge {a}-{b}: rest {rest}, posed {now}"
                );
                edges += 1;
            }
        }
    }
    assert_eq!(edges, 9 * 16 + 8 * 16);
}

#[test]
fn two_phase_dqs_reproduces_a_scaled_joint_for_single_influences() {
    let entry = entry_trs(
        Vec3::new(1.0, 2.0, -3.0),
        Quat::from_axis_angle(Vec3::new(0.2, 1.0, 0.3).normalize(), 1.1),
        Vec3::new(2.0, 0.5, 1.5),
    );
    let palette = [rigid(Vec3::X, Quat::IDENTITY), entry];
    let cylinder = Cylinder::new(1.0, 0.4, 5, 12);
    let influences = cylinder.two_joint_ramp(-2.0, -1.0);
    let (posed, normals) = skin(
        &cylinder.positions,
        &cylinder.normals,
        &influences,
        &palette,
        SkinningMethod::Dqs,
    );
    let inverse_transpose = Mat3::from_mat4(entry.matrix).inverse().transpose();
    for v in 0..posed.len() {
        let expected = entry.matrix.transform_point3(cylinder.positions[v]);
        assert!(
            (posed[v] - expected).length() < 1e-5,
            "vertex {v}: {} vs matrix {}",
            posed[v],
            expected
        );
        let expected_n = (inverse_transpose * cylinder.normals[v]).normalize();
        assert!(
            (normals[v] - expected_n).length() < 1e-5,
            "normal {v}: {} vs inverse transpose {}",
            normals[v],
            expected_n
        );
    }
}

/// Normals in single-joint regions stay unit and perpendicular to the skinned surface's
/// tangents (the axial edge to the next ring and the chord between both neighbours on the
/// ring), for rigid and scaled joints and both methods.
#[test]
fn normals_stay_unit_and_perpendicular_in_single_joint_regions() {
    let cylinder = Cylinder::new(3.0, 0.5, 13, 24);
    let influences = cylinder.two_joint_ramp(1.0, 2.0);
    let rotation = Quat::from_axis_angle(Vec3::new(0.3, 0.8, -0.5).normalize(), 1.7);
    let palettes = [
        [
            rigid(Vec3::ZERO, Quat::IDENTITY),
            rigid(Vec3::new(0.5, 1.0, 0.0), rotation),
        ],
        [
            entry_trs(Vec3::ZERO, Quat::IDENTITY, Vec3::new(1.0, 2.0, 0.5)),
            entry_trs(Vec3::new(0.5, 1.0, 0.0), rotation, Vec3::new(0.7, 1.3, 2.0)),
        ],
    ];
    for palette in &palettes {
        for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
            let (posed, normals) = skin(
                &cylinder.positions,
                &cylinder.normals,
                &influences,
                palette,
                method,
            );
            let mut checked = 0;
            for i in 0..cylinder.rings - 1 {
                let x = cylinder.positions[cylinder.index(i, 0)].x;
                let x_next = cylinder.positions[cylinder.index(i + 1, 0)].x;
                let single = x_next <= 1.0 || x >= 2.0;
                if !single {
                    continue;
                }
                for j in 0..cylinder.segments {
                    let v = cylinder.index(i, j);
                    let n = normals[v];
                    assert!(
                        (n.length() - 1.0).abs() < 1e-5,
                        "{method:?} normal {v}: {n}"
                    );
                    let axial = (posed[cylinder.index(i + 1, j)] - posed[v]).normalize();
                    let chord = (posed[cylinder.index(i, j + 1)]
                        - posed[cylinder.index(i, j + cylinder.segments - 1)])
                    .normalize();
                    assert!(n.dot(axial).abs() < 1e-5, "{method:?} vertex {v}: n·axial");
                    assert!(n.dot(chord).abs() < 1e-5, "{method:?} vertex {v}: n·chord");
                    checked += 1;
                }
            }
            assert!(
                checked >= 24 * 8,
                "too few single-joint vertices: {checked}"
            );
        }
    }
}

#[test]
fn candy_wrapper_dqs_keeps_volume_lbs_collapses() {
    let cylinder = Cylinder::new(2.0, 0.5, 21, 32);
    let influences = cylinder.two_joint_ramp(0.5, 1.5);
    // Joint 1 sits at x = 1 and twists 180° about the cylinder's axis:
    // joint world × inverse bind = T(1,0,0) · R_x(π) · T(−1,0,0).
    let twist = Quat::from_rotation_x(std::f32::consts::PI);
    let pivot = Vec3::X;
    let palette = [
        rigid(Vec3::ZERO, Quat::IDENTITY),
        rigid(pivot - twist * pivot, twist),
    ];
    let mid_ring = 10;
    let rest_area = ring_area(&cylinder.positions, &cylinder, mid_ring);
    let mut ratios = [0.0f32; 2];
    for (k, method) in [SkinningMethod::Dqs, SkinningMethod::Lbs]
        .into_iter()
        .enumerate()
    {
        let (posed, _) = skin(
            &cylinder.positions,
            &cylinder.normals,
            &influences,
            &palette,
            method,
        );
        ratios[k] = ring_area(&posed, &cylinder, mid_ring) / rest_area;
        // The ends follow their joints exactly.
        let end = cylinder.index(cylinder.rings - 1, 3);
        let expected = palette[1].matrix.transform_point3(cylinder.positions[end]);
        assert!(
            (posed[end] - expected).length() < 1e-5,
            "{method:?} end ring"
        );
    }
    println!(
        "candy wrapper mid cross-section kept: DQS {:.4}, LBS {:.4}",
        ratios[0], ratios[1]
    );
    assert!(ratios[0] >= 0.9, "DQS keeps {:.3} of the area", ratios[0]);
    assert!(ratios[1] < 0.5, "LBS keeps {:.3} of the area", ratios[1]);
}

/// A rig with three mesh nodes: a mirrored unskinned node, a skinned node whose own
/// transform must be ignored, and a node outside the default scene.
fn scene_rig() -> (Rig, FramePose) {
    let triangle = |x: f32| Primitive {
        tangents: None,
        topology: Topology::Triangles,
        positions: vec![Vec3::new(x, 0.0, 0.0), Vec3::new(x, 1.0, 0.0), Vec3::Z],
        normals: Some(vec![Vec3::X; 3]),
        uvs: None,
        uvs1: None,
        colors: None,
        influences: None,
        indices: vec![0, 1, 2],
        targets: vec![MorphTarget {
            tangents: None,
            positions: Some(vec![Vec3::Y; 3]),
            normals: None,
        }],
        material: None,
    };
    let mut skinned = triangle(0.0);
    let mut joints = [0u16; 8];
    joints[1] = 1;
    let mut half = [0f32; 8];
    half[0] = 0.5;
    half[1] = 0.5;
    skinned.influences = Some(Influences {
        joints: vec![joints; 3],
        weights: vec![half, [0.0; 8], half],
        count: 4,
    });
    let node = |name: &str, parent, children: Vec<usize>, mesh, skin, translation| Node {
        name: Some(name.to_string()),
        gltf_index: 0,
        parent,
        children,
        rest: Trs {
            translation,
            ..Trs::IDENTITY
        },
        rest_matrix: None,
        mesh,
        skin,
        camera: None,
        weights: None,
        gpu_instances: Vec::new(),
    };
    let rig = Rig {
        nodes: vec![
            node("mirrored", None, vec![1], Some(0), None, Vec3::ZERO),
            node(
                "skinned",
                Some(0),
                vec![],
                Some(1),
                Some(0),
                Vec3::splat(7.0),
            ),
            node("joint", None, vec![], None, None, Vec3::ZERO),
            node("elsewhere", None, vec![], Some(0), None, Vec3::ZERO),
        ],
        scenes: vec![Scene {
            name: None,
            roots: vec![0, 2],
        }],
        default_scene: Some(0),
        skins: vec![Skin {
            name: None,
            joints: vec![2, 0],
            inverse_bind: vec![Mat4::IDENTITY; 2],
            skeleton: None,
        }],
        meshes: vec![
            Mesh {
                name: None,
                primitives: vec![triangle(1.0)],
                weights: vec![0.5],
            },
            Mesh {
                name: None,
                primitives: vec![skinned],
                weights: vec![0.0],
            },
        ],
        ..Default::default()
    };
    let mirror = Mat4::from_scale(Vec3::new(-1.0, 2.0, 1.0));
    let frame = FramePose {
        locals: rig.rest_pose(),
        world: vec![
            mirror,
            mirror * Mat4::from_translation(Vec3::splat(7.0)),
            Mat4::IDENTITY,
            Mat4::IDENTITY,
        ],
        // Node 0 takes its mesh's default weights (empty here), node 1 the frame's.
        morph_weights: vec![vec![], vec![1.0], vec![], vec![]],
        palettes: vec![vec![
            rigid(Vec3::new(0.0, 0.0, 2.0), Quat::IDENTITY),
            rigid(Vec3::new(0.0, 0.0, 4.0), Quat::IDENTITY),
        ]],
    };
    (rig, frame)
}

#[test]
fn scene_poser_applies_the_node_rules() {
    let (rig, frame) = scene_rig();
    let mut poser = ScenePoser::new(&rig);
    let posed = poser.pose(&rig, &frame, SkinningMethod::Dqs).unwrap();
    assert_eq!(
        posed.len(),
        2,
        "the node outside the default scene is not posed"
    );

    let mirrored = &posed[0];
    assert_eq!(
        (mirrored.node, mirrored.mesh, mirrored.primitive),
        (0, 0, 0)
    );
    assert!(!mirrored.skinned);
    assert!(
        mirrored.flip_winding,
        "negative determinant flips the winding"
    );
    // Morphed by the mesh default weight 0.5 along +Y, then mirrored and stretched.
    assert_eq!(mirrored.positions[0], Vec3::new(-1.0, 1.0, 0.0));
    assert_eq!(mirrored.positions[1], Vec3::new(-1.0, 3.0, 0.0));
    // The inverse transpose of the mirror keeps the normal pointing away from the surface.
    assert_eq!(mirrored.normals.as_ref().unwrap()[0], -Vec3::X);

    let skinned = &posed[1];
    assert!(skinned.skinned && !skinned.flip_winding);
    // Joint blend = translation (0, 0, 3); the node's own translation (7, 7, 7) is ignored.
    assert!((skinned.positions[0] - Vec3::new(0.0, 1.0, 3.0)).length() < 1e-6);
    // Zero-weight vertex: morphed bind position, unmoved.
    assert_eq!(skinned.positions[1], Vec3::new(0.0, 2.0, 0.0));
    assert!((skinned.positions[2] - Vec3::new(0.0, 1.0, 4.0)).length() < 1e-6);
}

#[test]
fn scene_poser_reuses_its_buffers() {
    let (rig, mut frame) = scene_rig();
    let mut poser = ScenePoser::new(&rig);
    let first: Vec<*const Vec3> = poser
        .pose(&rig, &frame, SkinningMethod::Lbs)
        .unwrap()
        .iter()
        .map(|p| p.positions.as_ptr())
        .collect();
    frame.palettes[0][0] = rigid(Vec3::new(1.0, 0.0, 0.0), Quat::IDENTITY);
    let second = poser.pose(&rig, &frame, SkinningMethod::Lbs).unwrap();
    let again: Vec<*const Vec3> = second.iter().map(|p| p.positions.as_ptr()).collect();
    assert_eq!(first, again, "positions buffers were reallocated");
    assert!((second[1].positions[0] - Vec3::new(0.5, 1.0, 2.0)).length() < 1e-6);
}

#[test]
fn scene_poser_follows_edits_to_the_influences_and_reports_bad_ones() {
    // The poser keeps prepared influences per primitive: an edit to the rig's influences
    // between frames must be what the next frame skins, and a joint the edit puts outside
    // the palette the typed error.
    let (mut rig, frame) = scene_rig();
    let mut poser = ScenePoser::new(&rig);
    for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
        let before = poser.pose(&rig, &frame, method).unwrap()[1].positions[0];
        assert!((before - Vec3::new(0.0, 1.0, 3.0)).length() < 1e-6);
        let influences = rig.meshes[1].primitives[0].influences.as_mut().unwrap();
        influences.weights[0] = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let after = poser.pose(&rig, &frame, method).unwrap()[1].positions[0];
        assert_eq!(after, Vec3::new(0.0, 1.0, 4.0), "{method:?}: edit applied");
        // The same result as a fresh poser's.
        let fresh = ScenePoser::new(&rig).pose(&rig, &frame, method).unwrap()[1].clone();
        assert_eq!(poser.posed()[1], fresh, "{method:?}");
        let influences = rig.meshes[1].primitives[0].influences.as_mut().unwrap();
        influences.joints[2][1] = 2;
        let err = poser.pose(&rig, &frame, method).unwrap_err();
        let SkinError::InPrimitive { error, .. } = err else {
            panic!("{method:?}: {err:?}");
        };
        assert_eq!(
            *error,
            SkinError::JointOutOfPalette {
                vertex: 2,
                slot: 1,
                joint: 2,
                palette_len: 2
            }
        );
        // Put back for the next method.
        let influences = rig.meshes[1].primitives[0].influences.as_mut().unwrap();
        influences.joints[2][1] = 1;
        influences.weights[0] = influences.weights[2];
    }
}

#[test]
fn scene_poser_reports_missing_frame_data() {
    let (rig, mut frame) = scene_rig();
    frame.palettes.clear();
    let err = ScenePoser::new(&rig)
        .pose(&rig, &frame, SkinningMethod::Dqs)
        .unwrap_err();
    assert!(err.to_string().contains("no palette"), "{err}");
    frame.world.truncate(1);
    let err = ScenePoser::new(&rig)
        .pose(&rig, &frame, SkinningMethod::Dqs)
        .unwrap_err();
    assert!(err.to_string().contains("world matrix"), "{err}");
}

// ---------------------------------------------------------------------------------------
// Sample models against an independent, straightforward f64 implementation.

mod reference {
    //! Textbook skinning in f64 from the frame's world matrices and the skins' inverse bind
    //! matrices: LBS as `Σ wᵢ Mᵢ`, DQS with the polar split `M₃ = R S` (R proper),
    //! `x' = q (Σ wᵢ Sᵢ x)` with `q` the sign-aligned, normalised blend of the rigid parts,
    //! normals by the inverse transpose.

    use glam::{DMat3, DMat4, DQuat, DVec3, DVec4, Vec3};
    use rigblend::anim::FramePose;
    use rigblend::scene::Rig;
    use rigblend::skin::SkinningMethod;

    fn polar(m: DMat3) -> DMat3 {
        let mut x = m;
        for _ in 0..100 {
            let next = (x + x.inverse().transpose()) * 0.5;
            let done = (next - x).to_cols_array().iter().all(|d| d.abs() < 1e-15);
            x = next;
            if done {
                break;
            }
        }
        if x.determinant() < 0.0 {
            -x
        } else {
            x
        }
    }

    /// One posed primitive: positions and normals (when the primitive has normals).
    pub fn pose(
        rig: &Rig,
        frame: &FramePose,
        node: usize,
        mesh: usize,
        primitive: usize,
        method: SkinningMethod,
    ) -> (Vec<DVec3>, Option<Vec<DVec3>>) {
        let prim = &rig.meshes[mesh].primitives[primitive];
        let n = &rig.nodes[node];
        let frame_weights = &frame.morph_weights[node];
        let weights: &[f32] = if !frame_weights.is_empty() {
            frame_weights
        } else {
            n.weights.as_deref().unwrap_or(&rig.meshes[mesh].weights)
        };
        let d = |v: Vec3| v.as_dvec3();
        let skin = n.skin.filter(|_| prim.influences.is_some());
        // Per joint: matrix, rotation R, stretch S, translation.
        let joints: Vec<(DMat4, DQuat, DMat3, DVec3)> = match skin {
            Some(s) => rig.skins[s]
                .joints
                .iter()
                .zip(&rig.skins[s].inverse_bind)
                .map(|(&j, ib)| {
                    let m = frame.world[j].as_dmat4() * ib.as_dmat4();
                    let m3 = DMat3::from_mat4(m);
                    let r = polar(m3);
                    let q = DQuat::from_mat3(&r).normalize();
                    (m, q, r.transpose() * m3, m.w_axis.truncate())
                })
                .collect(),
            None => vec![],
        };
        let world = frame.world[node].as_dmat4();
        let mut positions = Vec::new();
        let mut normals = prim.normals.as_ref().map(|_| Vec::new());
        for v in 0..prim.positions.len() {
            let mut p = d(prim.positions[v]);
            let mut nr = prim.normals.as_ref().map_or(DVec3::ZERO, |ns| d(ns[v]));
            for (t, &w) in prim.targets.iter().zip(weights) {
                if let Some(dp) = &t.positions {
                    p += d(dp[v]) * w as f64;
                }
                if let Some(dn) = &t.normals {
                    nr += d(dn[v]) * w as f64;
                }
            }
            let (out_p, out_n) = match (skin, &prim.influences) {
                (Some(_), Some(inf)) => {
                    let total: f64 = inf.weights[v][..inf.count].iter().map(|&w| w as f64).sum();
                    if total <= 0.0 {
                        (p, nr)
                    } else {
                        let slots: Vec<(usize, f64)> = (0..inf.count)
                            .filter(|&k| inf.weights[v][k] != 0.0)
                            .map(|k| (inf.joints[v][k] as usize, inf.weights[v][k] as f64 / total))
                            .collect();
                        match method {
                            SkinningMethod::Lbs => {
                                let mut m = DMat4::ZERO;
                                for &(j, w) in &slots {
                                    m += joints[j].0 * w;
                                }
                                let it = DMat3::from_mat4(m).inverse().transpose();
                                (m.transform_point3(p), it * nr)
                            }
                            SkinningMethod::Dqs => {
                                let mut pivot = slots[0];
                                for &s in &slots {
                                    if s.1 > pivot.1 {
                                        pivot = s;
                                    }
                                }
                                let qp = joints[pivot.0].1;
                                let mut a = DMat3::ZERO;
                                let mut real = DVec4::ZERO;
                                let mut dual = DVec4::ZERO;
                                for &(j, w) in &slots {
                                    let (_, q, s, t) = joints[j];
                                    a += s * w;
                                    let sign = if qp.dot(q) < 0.0 { -w } else { w };
                                    // dual = ½ (0, t) ⊗ q
                                    let dq = DQuat::from_xyzw(t.x, t.y, t.z, 0.0) * q * 0.5;
                                    real += DVec4::from(q) * sign;
                                    dual += DVec4::from(dq) * sign;
                                }
                                let len = real.length();
                                let r = DQuat::from_vec4(real / len);
                                let dd = DQuat::from_vec4(dual / len);
                                let t = dd * r.conjugate() * 2.0;
                                let t = DVec3::new(t.x, t.y, t.z);
                                let it = a.inverse().transpose();
                                (r * (a * p) + t, r * (it * nr))
                            }
                        }
                    }
                }
                _ => (
                    world.transform_point3(p),
                    DMat3::from_mat4(world).inverse().transpose() * nr,
                ),
            };
            positions.push(out_p);
            if let Some(ns) = normals.as_mut() {
                ns.push(out_n.normalize_or_zero());
            }
        }
        (positions, normals)
    }
}

/// Three keyframe times of a clip: its first, a middle and its last keyframe.
fn keyframe_times(rig: &Rig, clip: usize) -> Vec<f32> {
    let mut times: Vec<f32> = rig.clips[clip]
        .channels
        .iter()
        .flat_map(|c| c.times.iter().copied())
        .collect();
    times.sort_by(f32::total_cmp);
    times.dedup();
    vec![times[0], times[times.len() / 2], times[times.len() - 1]]
}

#[test]
fn sample_models_match_an_independent_f64_implementation() {
    use rigblend::anim::{ClipWeight, Evaluator, PoseRequest};
    for name in ["RiggedSimple", "CesiumMan", "Fox"] {
        let Some(path) = support::sample_file(&format!("{name}/glTF-Binary/{name}.glb")) else {
            return;
        };
        let rig =
            rigblend::import::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut evaluator = Evaluator::new(&rig);
        let mut poser = ScenePoser::new(&rig);
        for clip in 0..rig.clips.len().min(3) {
            for time in keyframe_times(&rig, clip) {
                let clips = [ClipWeight { clip, weight: 1.0 }];
                let frame = evaluator
                    .evaluate(&rig, &PoseRequest::new(&clips, time))
                    .unwrap_or_else(|e| panic!("{name} clip {clip} t={time}: {e}"))
                    .clone();
                for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
                    let posed = poser.pose(&rig, &frame, method).unwrap();
                    assert!(!posed.is_empty(), "{name}: nothing posed");
                    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
                    for p in posed.iter().flat_map(|p| &p.positions) {
                        lo = lo.min(*p);
                        hi = hi.max(*p);
                    }
                    let extent = f64::from((hi - lo).max_element());
                    let (mut dp, mut dn) = (0.0f64, 0.0f64);
                    for pp in posed {
                        let (rp, rn) =
                            reference::pose(&rig, &frame, pp.node, pp.mesh, pp.primitive, method);
                        for (v, r) in rp.iter().enumerate() {
                            dp = dp.max((pp.positions[v].as_dvec3() - *r).abs().max_element());
                        }
                        if let (Some(ours), Some(theirs)) = (&pp.normals, &rn) {
                            for (v, r) in theirs.iter().enumerate() {
                                dn = dn.max((ours[v].as_dvec3() - *r).abs().max_element());
                            }
                        }
                    }
                    println!(
                        "{name} clip {clip} t={time:.3} {method:?}: max |Δp| = {:.2e} of extent {extent:.3}, max |Δn| = {dn:.2e}",
                        dp / extent
                    );
                    assert!(
                        dp <= 1e-5 * extent,
                        "{name} {method:?} t={time}: |Δp| {dp:e}"
                    );
                    assert!(dn <= 1e-4, "{name} {method:?} t={time}: |Δn| {dn:e}");
                }
            }
        }
    }
}

#[test]
fn parallel_run_gives_the_same_bits() {
    let mut rng = Stream(99);
    let palette: Vec<PaletteEntry> = (0..16)
        .map(|_| entry_trs(rng.vec3(), rng.rotation(), Vec3::new(1.0, 1.2, 0.9)))
        .collect();
    let n = 10_000;
    let positions: Vec<Vec3> = (0..n).map(|_| rng.vec3()).collect();
    let normals: Vec<Vec3> = (0..n).map(|_| rng.vec3().normalize()).collect();
    let mut influences = Influences {
        count: 4,
        ..Default::default()
    };
    for _ in 0..n {
        let mut j = [0u16; 8];
        let mut w = [0f32; 8];
        for k in 0..4 {
            j[k] = (rng.next_f32() * 15.99) as u16;
            w[k] = rng.next_f32();
        }
        influences.joints.push(j);
        influences.weights.push(w);
    }
    let prepared = PreparedInfluences::new(influences.clone()).unwrap();
    for (method, prepared) in [SkinningMethod::Dqs, SkinningMethod::Lbs]
        .into_iter()
        .flat_map(|m| [(m, None), (m, Some(&prepared))])
    {
        let (serial_p, serial_n) = skin(&positions, &normals, &influences, &palette, method);
        let mut par_p = vec![Vec3::ZERO; n];
        let mut par_n = vec![Vec3::ZERO; n];
        SkinJob {
            out_tangents: None,
            tangents: None,
            positions: &positions,
            normals: Some(&normals),
            targets: &[],
            morph_weights: &[],
            deform: match prepared {
                None => Deform::Skinned {
                    influences: &influences,
                    palette: &palette,
                    method,
                },
                Some(influences) => Deform::Prepared {
                    influences,
                    palette: &palette,
                    method,
                },
            },
            out_positions: &mut par_p,
            out_normals: Some(&mut par_n),
        }
        .run_parallel()
        .unwrap();
        let form = if prepared.is_some() {
            "prepared"
        } else {
            "raw"
        };
        assert_eq!(serial_p, par_p, "{method:?} {form} positions");
        assert_eq!(serial_n, par_n, "{method:?} {form} normals");
    }
}
