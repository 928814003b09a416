//! The raster and shading rules of `docs/render-spec.md`, checked on small synthetic frames:
//! fill rule on shared edges, depth order, order independence, culling, winding flip, SSAA
//! resolve, textures, encoding round trips.

use glam::{Mat4, Vec2, Vec3, Vec4};
use rigblend::output::{write_animation, write_png, AnimationFormat, OutputError};
use rigblend::raster::rules::{
    covers, edge_weights, raster_layer, raster_triangle, raster_triangle_reference, sample_center,
    sample_depth, setup_triangle, visibility_key, SnappedVertex, TriangleSetup, EMPTY_KEY,
    GUARD_BAND,
};
use rigblend::raster::shade::{quantize, AMBIENT};
use rigblend::raster::{
    render_cpu, srgb, Background, CpuRenderer, DrawItem, FrameSettings, RenderError, RenderOutput,
    Vertices, View,
};
use rigblend::scene::{Filter, Image, Material, MinFilter, TextureRef, UvTransform, Wrap};

/// A small deterministic generator (64-bit LCG, high bits) so the tests need no RNG crate.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 33) as u32
    }

    fn range(&mut self, lo: i32, hi: i32) -> i32 {
        lo + (self.next() % (hi - lo) as u32) as i32
    }
}

fn sv(x: i32, y: i32, z: u32) -> SnappedVertex {
    SnappedVertex { x, y, z }
}

/// How many of `triangles` cover each sample, each triangle rasterised on its own.
fn coverage_counts(triangles: &[[SnappedVertex; 3]], w: u32, h: u32) -> Vec<u32> {
    let mut counts = vec![0u32; (w * h) as usize];
    let mut buffer = vec![EMPTY_KEY; (w * h) as usize];
    for tri in triangles {
        // Double-sided so that both windings are rasterised.
        let Some(setup) = setup_triangle(*tri, false, true, w, h) else {
            continue;
        };
        buffer.fill(EMPTY_KEY);
        raster_triangle(&setup, 0, &mut buffer, 0, w);
        for (count, &key) in counts.iter_mut().zip(&buffer) {
            *count += u32::from(key != EMPTY_KEY);
        }
    }
    counts
}

/// The run-and-stepped-quotient raster ([`raster_triangle`]) gives exactly the keys of the
/// rule's per-sample test ([`raster_triangle_reference`]): random triangles of every size
/// (sub-sample slivers to guard-band-spanning ones, vertices on sample centres, both
/// windings, random depths), written over random prior keys into bands of random height.
#[test]
fn fast_raster_equals_the_per_sample_rule() {
    let mut rng = Lcg(0x5eed_0010);
    let band = GUARD_BAND as i32;
    let mut covered = 0usize;
    for case in 0..4000 {
        let (w, h) = (1 + rng.next() % 40, 1 + rng.next() % 40);
        let reach = match case % 4 {
            0 => 4 * 256,
            1 => 48 * 256,
            2 => 2000 * 256,
            _ => band,
        };
        let vertex = |rng: &mut Lcg| {
            let (mut x, mut y) = (rng.range(-reach, reach), rng.range(-reach, reach));
            if rng.next() % 4 == 0 {
                // On a sample centre, where the top-left rule decides.
                (x, y) = (x.div_euclid(256) * 256 + 128, y.div_euclid(256) * 256 + 128);
            }
            sv(x, y, rng.next() % (1 << 24))
        };
        let mut tri = [vertex(&mut rng), vertex(&mut rng), vertex(&mut rng)];
        if case % 3 == 0 {
            // A sliver: the third vertex close to the first edge.
            let [a, b, _] = tri;
            tri[2] = sv(
                (a.x / 2 + b.x / 2).saturating_add(rng.range(-300, 300)),
                (a.y / 2 + b.y / 2).saturating_add(rng.range(-300, 300)),
                rng.next() % (1 << 24),
            );
        }
        let Some(setup) = setup_triangle(tri, false, true, w, h) else {
            continue;
        };
        let prior: Vec<u64> = (0..w * h)
            .map(|_| match rng.next() % 3 {
                0 => EMPTY_KEY,
                _ => (u64::from(rng.next() % (1 << 24)) << 32) | 3,
            })
            .collect();
        let mut fast = prior.clone();
        let mut reference = prior.clone();
        let band_rows = 1 + rng.next() % h;
        for row0 in (0..h).step_by(band_rows as usize) {
            let rows = band_rows.min(h - row0);
            let range = (row0 * w) as usize..((row0 + rows) * w) as usize;
            raster_triangle(&setup, 9, &mut fast[range.clone()], row0, w);
            raster_triangle_reference(&setup, 9, &mut reference[range], row0, w);
        }
        assert_eq!(fast, reference, "case {case}: {tri:?} in {w}x{h}");
        covered += reference.iter().filter(|&&k| k & 0xFFFF_FFFF == 9).count();
    }
    assert!(covered > 100_000, "the cases cover samples: {covered}");
}

/// A random triangle for the raster comparisons, by `case`: small, medium, large and
/// guard-band-spanning reaches; slivers along the first edge; vertices on sample centres
/// (top-left ties); axis-aligned edges through a row or column of centres (exact zero
/// weights along a whole row); vertices at the guard band itself.
fn hostile_triangle(rng: &mut Lcg, case: u32) -> [SnappedVertex; 3] {
    let band = GUARD_BAND as i32;
    let reach = match case % 5 {
        0 => 4 * 256,
        1 => 48 * 256,
        2 => 300 * 256,
        3 => 2000 * 256,
        _ => band,
    };
    let centre = |v: i32| v.div_euclid(256) * 256 + 128;
    let vertex = |rng: &mut Lcg| {
        let (mut x, mut y) = (rng.range(-reach, reach), rng.range(-reach, reach));
        if rng.next() % 3 == 0 {
            (x, y) = (centre(x), centre(y));
        }
        sv(x, y, rng.next() % (1 << 24))
    };
    let mut tri = [vertex(rng), vertex(rng), vertex(rng)];
    match case % 7 {
        0 => {
            // A sliver: the third vertex close to the first edge.
            let [a, b, _] = tri;
            tri[2] = sv(
                (a.x / 2 + b.x / 2).saturating_add(rng.range(-300, 300)),
                (a.y / 2 + b.y / 2).saturating_add(rng.range(-300, 300)),
                rng.next() % (1 << 24),
            );
        }
        1 => {
            // A horizontal and a vertical edge through sample centres.
            tri[1].y = tri[0].y;
            tri[2].x = tri[0].x;
        }
        2 => {
            // Vertices on the guard band's edge.
            for v in &mut tri {
                if rng.next() % 2 == 0 {
                    v.x = if rng.next() % 2 == 0 { band } else { -band };
                }
                if rng.next() % 2 == 0 {
                    v.y = if rng.next() % 2 == 0 { band } else { -band };
                }
            }
        }
        _ => {}
    }
    tri
}

/// The raster ([`raster_triangle`]) and the layer raster ([`raster_layer`]) give exactly
/// the per-sample rule's keys, the layer's over random lower bounds: random and hostile
/// triangles (see [`hostile_triangle`]) in frames from 1 to 140 samples wide (narrow boxes
/// tested per sample and wide ones by covered runs), over random prior keys, in bands of
/// random height.
#[test]
fn raster_and_layer_equal_the_per_sample_rule_on_hostile_triangles() {
    let mut rng = Lcg(0x5eed_0b10);
    let mut covered = 0usize;
    for case in 0..6000u32 {
        let (w, h) = match case % 3 {
            0 => (1 + rng.next() % 40, 1 + rng.next() % 40),
            1 => (1 + rng.next() % 140, 1 + rng.next() % 24),
            _ => (1 + rng.next() % 9, 1 + rng.next() % 9),
        };
        let tri = hostile_triangle(&mut rng, case);
        let Some(setup) = setup_triangle(tri, false, true, w, h) else {
            continue;
        };
        let id = rng.next() >> 1;
        let prior: Vec<u64> = (0..w * h)
            .map(|_| match rng.next() % 3 {
                0 => EMPTY_KEY,
                _ => (u64::from(rng.next() % (1 << 24)) << 32) | 3,
            })
            .collect();
        let lower: Vec<u64> = (0..w * h)
            .map(|_| match rng.next() % 4 {
                0 => 0,
                1 => EMPTY_KEY,
                _ => (u64::from(rng.next() % (1 << 24)) << 32) | u64::from(rng.next()),
            })
            .collect();
        // The rule, sample by sample.
        let mut reference = prior.clone();
        let mut layer = prior.clone();
        for j in 0..h {
            for i in 0..w {
                let (px, py) = sample_center(i, j);
                let weights = edge_weights(&setup, px, py);
                let inside = (setup.bounds.x0..=setup.bounds.x1).contains(&i)
                    && (setup.bounds.y0..=setup.bounds.y1).contains(&j);
                if inside && covers(&setup, weights) {
                    let at = (j * w + i) as usize;
                    let key = visibility_key(sample_depth(&setup, weights), id);
                    reference[at] = reference[at].min(key);
                    if key >= lower[at] {
                        layer[at] = layer[at].min(key);
                    }
                }
            }
        }
        let band_rows = 1 + rng.next() % h;
        let mut keys = prior.clone();
        let mut peeled = prior.clone();
        for row0 in (0..h).step_by(band_rows as usize) {
            let rows = band_rows.min(h - row0);
            let range = (row0 * w) as usize..((row0 + rows) * w) as usize;
            raster_triangle(&setup, id, &mut keys[range.clone()], row0, w);
            raster_layer(
                &setup,
                id,
                &mut peeled[range.clone()],
                &lower[range],
                row0,
                w,
            );
        }
        assert_eq!(keys, reference, "case {case}: {tri:?} in {w}x{h}");
        assert_eq!(peeled, layer, "layer, case {case}: {tri:?} in {w}x{h}");
        covered += reference
            .iter()
            .filter(|&&k| k & 0xFFFF_FFFF == u64::from(id))
            .count();
    }
    assert!(covered > 100_000, "the cases cover samples: {covered}");
}

#[test]
fn grid_with_edges_through_sample_centres_covers_every_sample_once() {
    // A 5×5 grid of cells, corners on sample centres (256 k + 128), larger than the 8×8
    // frame: horizontal, vertical and 45° diagonal shared edges all pass exactly through
    // sample centres. Diagonals alternate, and every other cell lists its vertices
    // clockwise, so both orientations (and the 1↔2 swap) meet on shared edges.
    let line = |k: i32| 128 + 256 * (3 * k - 3);
    let mut triangles = Vec::new();
    for cy in 0..5 {
        for cx in 0..5 {
            let a = sv(line(cx), line(cy), 0);
            let b = sv(line(cx + 1), line(cy), 0);
            let c = sv(line(cx + 1), line(cy + 1), 0);
            let d = sv(line(cx), line(cy + 1), 0);
            let (t0, t1) = if (cx + cy) % 2 == 0 {
                ([a, b, c], [a, c, d])
            } else {
                ([a, b, d], [b, c, d])
            };
            if (cx * 5 + cy) % 2 == 0 {
                triangles.push(t0);
                triangles.push(t1);
            } else {
                triangles.push([t0[0], t0[2], t0[1]]);
                triangles.push([t1[0], t1[2], t1[1]]);
            }
        }
    }
    let counts = coverage_counts(&triangles, 8, 8);
    for (s, &c) in counts.iter().enumerate() {
        assert_eq!(c, 1, "sample ({}, {}) covered {c} times", s % 8, s / 8);
    }
}

#[test]
fn fans_around_arbitrary_centres_cover_every_sample_once() {
    // A convex fan containing the whole 8×8 frame: interior vertex at a random subpixel
    // position, ring vertices far outside. Every sample is covered by exactly one triangle.
    let mut rng = Lcg(7);
    for _ in 0..40 {
        let centre = sv(rng.range(0, 2048), rng.range(0, 2048), 0);
        let n = rng.range(5, 14);
        let mut ring = Vec::new();
        for k in 0..n {
            let angle =
                (k as f32 + 0.3 * (rng.next() % 3) as f32) * std::f32::consts::TAU / n as f32;
            let x = 1024.0 + 9000.0 * angle.cos();
            let y = 1024.0 + 9000.0 * angle.sin();
            ring.push(sv(x as i32, y as i32, 0));
        }
        let triangles: Vec<_> = (0..ring.len())
            .map(|k| [centre, ring[k], ring[(k + 1) % ring.len()]])
            .collect();
        let counts = coverage_counts(&triangles, 8, 8);
        assert!(
            counts.iter().all(|&c| c == 1),
            "centre {centre:?}, {n} spokes: counts {counts:?}"
        );
    }
}

fn identity_view() -> View {
    View {
        view_proj: Mat4::IDENTITY,
        light_dirs: [Vec3::Z, Vec3::X],
    }
}

fn settings(width: u32, height: u32, ssaa: u32) -> FrameSettings {
    FrameSettings {
        width,
        height,
        ssaa,
        background: Background::Opaque(Vec4::new(0.0, 0.0, 0.0, 1.0)),
        ..FrameSettings::default()
    }
}

fn material(color: Vec4, double_sided: bool) -> Material {
    Material {
        base_color_factor: color,
        double_sided,
        ..Material::default()
    }
}

fn item<'a>(positions: &'a [Vec3], indices: &'a [u32], material: &'a Material) -> DrawItem<'a> {
    DrawItem {
        tangents: None,
        vertices: Vertices::Host {
            positions,
            normals: None,
        },
        uvs: None,
        uvs1: None,
        colors: None,
        indices,
        material,
        texture: None,
        maps: rigblend::raster::MaterialMaps::default(),
        flip_winding: false,
    }
}

/// A counter-clockwise (front-facing) NDC triangle covering the frame centre, at depth z.
fn ccw_triangle(z: f32) -> [Vec3; 3] {
    [
        Vec3::new(-0.9, -0.9, z),
        Vec3::new(0.9, -0.8, z),
        Vec3::new(0.0, 0.9, z),
    ]
}

#[test]
fn nearer_triangle_wins_in_either_order() {
    let red = material(Vec4::new(1.0, 0.0, 0.0, 1.0), false);
    let green = material(Vec4::new(0.0, 1.0, 0.0, 1.0), false);
    let near = ccw_triangle(0.2);
    let far = ccw_triangle(0.7);
    let idx = [0u32, 1, 2];
    let near_item = item(&near, &idx, &red);
    let far_item = item(&far, &idx, &green);
    for (order, near_id) in [([near_item, far_item], 0u64), ([far_item, near_item], 1)] {
        let out = render_cpu(&order, &identity_view(), &settings(8, 8, 1)).unwrap();
        let centre = out.visibility[4 * 8 + 4];
        assert_eq!(
            centre & 0xFFFF_FFFF,
            near_id,
            "near triangle id at the centre"
        );
        let px = &out.rgba8[(4 * 8 + 4) * 4..(4 * 8 + 4) * 4 + 4];
        assert!(px[0] > 0 && px[1] == 0, "centre pixel is red: {px:?}");
    }
}

#[test]
fn renderer_is_order_independent_and_matches_a_sequential_reference() {
    // Many overlapping random triangles: the banded parallel renderer equals a plain
    // sequential raster of the same setups, and rasterising those setups in a shuffled
    // order gives the same buffer (minimum is order independent).
    let mut rng = Lcg(99);
    let mut positions = Vec::new();
    for _ in 0..300 * 3 {
        positions.push(Vec3::new(
            rng.range(-1100, 1100) as f32 / 1000.0,
            rng.range(-1100, 1100) as f32 / 1000.0,
            rng.range(50, 950) as f32 / 1000.0,
        ));
    }
    let indices: Vec<u32> = (0..positions.len() as u32).collect();
    let m = material(Vec4::ONE, true);
    let items = [item(&positions, &indices, &m)];
    let s = settings(37, 23, 2);
    let out = render_cpu(&items, &identity_view(), &s).unwrap();
    let (w, h) = (s.sample_width(), s.sample_height());
    let setups: Vec<(u32, TriangleSetup)> = positions
        .chunks(3)
        .enumerate()
        .filter_map(|(id, tri)| {
            let snap =
                |p: Vec3| rigblend::raster::rules::project_vertex(&Mat4::IDENTITY, p, w, h).snapped;
            let v = [snap(tri[0])?, snap(tri[1])?, snap(tri[2])?];
            Some((id as u32, setup_triangle(v, false, true, w, h)?))
        })
        .collect();
    assert!(setups.len() > 250, "most random triangles survive setup");
    let mut reference = vec![EMPTY_KEY; (w * h) as usize];
    for (id, setup) in &setups {
        raster_triangle(setup, *id, &mut reference, 0, w);
    }
    assert_eq!(
        out.visibility, reference,
        "renderer vs sequential reference"
    );
    let mut shuffled = setups.clone();
    for k in (1..shuffled.len()).rev() {
        shuffled.swap(k, rng.next() as usize % (k + 1));
    }
    let mut again = vec![EMPTY_KEY; (w * h) as usize];
    for (id, setup) in &shuffled {
        raster_triangle(setup, *id, &mut again, 0, w);
    }
    assert_eq!(again, reference, "shuffled raster order");
    assert!(reference.iter().filter(|&&k| k != EMPTY_KEY).count() > (w * h / 2) as usize);
}

fn centre_pixel(out: &RenderOutput) -> [u8; 4] {
    let at = ((out.height / 2 * out.width + out.width / 2) * 4) as usize;
    out.rgba8[at..at + 4].try_into().unwrap()
}

#[test]
fn back_faces_are_culled_unless_double_sided_and_then_lit_as_front() {
    let single = material(Vec4::ONE, false);
    let double = material(Vec4::ONE, true);
    let front = ccw_triangle(0.5);
    let back = [front[0], front[2], front[1]];
    let idx = [0u32, 1, 2];
    let view = identity_view();
    let s = settings(8, 8, 1);
    let lit_front = render_cpu(&[item(&front, &idx, &single)], &view, &s).unwrap();
    let culled = render_cpu(&[item(&back, &idx, &single)], &view, &s).unwrap();
    let kept = render_cpu(&[item(&back, &idx, &double)], &view, &s).unwrap();
    assert!(
        culled.visibility.iter().all(|&k| k == EMPTY_KEY),
        "back face culled"
    );
    assert_eq!(centre_pixel(&culled), [0, 0, 0, 255]);
    assert!(
        kept.visibility.iter().any(|&k| k != EMPTY_KEY),
        "double-sided kept"
    );
    // The face normal of the front triangle is +Z (the key light); the back face's face
    // normal is −Z, negated for a visible back face: both are lit identically.
    assert_eq!(centre_pixel(&kept), centre_pixel(&lit_front));
    assert!(centre_pixel(&lit_front)[0] == 255, "fully lit white");
    // Explicit normals that point away (−Z) on a back face are flipped the same way.
    let away = [Vec3::NEG_Z; 3];
    let with_normals = DrawItem {
        vertices: Vertices::Host {
            positions: &back,
            normals: Some(&away),
        },
        ..item(&back, &idx, &double)
    };
    let kept_normals = render_cpu(&[with_normals], &view, &s).unwrap();
    assert_eq!(centre_pixel(&kept_normals), centre_pixel(&lit_front));
}

#[test]
fn flip_winding_swaps_the_front_side_and_the_face_normal() {
    let single = material(Vec4::ONE, false);
    let front = ccw_triangle(0.5);
    let mirrored = [front[0], front[2], front[1]];
    let idx = [0u32, 1, 2];
    let view = identity_view();
    let s = settings(8, 8, 1);
    let reference = render_cpu(&[item(&front, &idx, &single)], &view, &s).unwrap();
    let flipped_ccw = DrawItem {
        flip_winding: true,
        ..item(&front, &idx, &single)
    };
    let culled = render_cpu(&[flipped_ccw], &view, &s).unwrap();
    assert!(culled.visibility.iter().all(|&k| k == EMPTY_KEY));
    let flipped_cw = DrawItem {
        flip_winding: true,
        ..item(&mirrored, &idx, &single)
    };
    let shown = render_cpu(&[flipped_cw], &view, &s).unwrap();
    assert_eq!(centre_pixel(&shown), centre_pixel(&reference));
}

/// A rectangle in NDC at depth 0.5 as two counter-clockwise triangles.
fn rectangle(x0: f32, y0: f32, x1: f32, y1: f32) -> ([Vec3; 4], [u32; 6]) {
    (
        [
            Vec3::new(x0, y0, 0.5),
            Vec3::new(x1, y0, 0.5),
            Vec3::new(x1, y1, 0.5),
            Vec3::new(x0, y1, 0.5),
        ],
        [0, 1, 2, 0, 2, 3],
    )
}

#[test]
fn ssaa_resolve_is_exact_on_a_half_covered_pattern() {
    // Frame 2×2 pixels at ssaa 2 (4×4 samples). The rectangle covers sample column 0 only
    // (x from sample edge 0 to 1), so pixel column 0 has 2 of 4 samples covered and pixel
    // column 1 none. Normals perpendicular to both lights: light = ambient exactly.
    let (positions, indices) = rectangle(-1.0, -1.0, -0.5, 1.0);
    let normals = [Vec3::Y; 4];
    let m = material(Vec4::new(0.8, 0.4, 0.2, 1.0), false);
    let view = View {
        view_proj: Mat4::IDENTITY,
        light_dirs: [Vec3::X, Vec3::Z],
    };
    let draw = DrawItem {
        vertices: Vertices::Host {
            positions: &positions,
            normals: Some(&normals),
        },
        ..item(&positions, &indices, &m)
    };
    let encode = srgb::encode_table();
    let levels = [0.8f32, 0.4, 0.2].map(|c| quantize(c * AMBIENT));
    let bg = Vec4::new(0.1, 0.5, 0.9, 1.0);
    let bg_levels = [bg.x, bg.y, bg.z].map(quantize);

    let opaque = FrameSettings {
        background: Background::Opaque(bg),
        ..settings(2, 2, 2)
    };
    let out = render_cpu(&[draw], &view, &opaque).unwrap();
    for y in 0..2 {
        let left = &out.rgba8[(y * 2) * 4..(y * 2) * 4 + 4];
        let right = &out.rgba8[(y * 2 + 1) * 4..(y * 2 + 1) * 4 + 4];
        for ch in 0..3 {
            let avg = (2 * levels[ch] + 2 * bg_levels[ch] + 2) / 4;
            assert_eq!(left[ch], encode[(avg >> 4) as usize], "opaque left ch {ch}");
            assert_eq!(
                right[ch],
                encode[(bg_levels[ch] >> 4) as usize],
                "background"
            );
        }
        assert_eq!((left[3], right[3]), (255, 255));
    }

    let transparent = FrameSettings {
        background: Background::Transparent,
        ..settings(2, 2, 2)
    };
    let out = render_cpu(&[draw], &view, &transparent).unwrap();
    let left = &out.rgba8[0..4];
    for ch in 0..3 {
        assert_eq!(
            left[ch],
            encode[(levels[ch] >> 4) as usize],
            "transparent ch {ch}"
        );
    }
    assert_eq!(left[3], ((2 * 255 + 2) / 4) as u8);
    assert_eq!(
        &out.rgba8[4..8],
        &[0, 0, 0, 0],
        "uncovered pixel is transparent"
    );

    // ssaa 4: the rectangle up to x = -0.75 covers sample column 0 of 4 (4 of 16).
    let (positions, indices) = rectangle(-1.0, -1.0, -0.75, 1.0);
    let draw = DrawItem {
        vertices: Vertices::Host {
            positions: &positions,
            normals: Some(&normals),
        },
        ..item(&positions, &indices, &m)
    };
    let out = render_cpu(&[draw], &view, &settings(2, 2, 4)).unwrap();
    for (ch, level) in levels.iter().enumerate() {
        let avg = (4 * level + 8) / 16;
        assert_eq!(out.rgba8[ch], encode[(avg >> 4) as usize], "ssaa 4 ch {ch}");
    }
}

#[test]
fn textures_sample_with_nearest_filter_and_wrap() {
    // A 2×2 texture on a full-frame quad, uv repeated twice: with nearest filtering every
    // output pixel shows the texel its centre maps to.
    let texels: [[u8; 4]; 4] = [
        [255, 0, 0, 255],
        [0, 255, 0, 255],
        [0, 0, 255, 255],
        [255, 255, 255, 255],
    ];
    let image = Image {
        name: None,
        width: 2,
        height: 2,
        rgba8: texels.concat(),
        mips: Vec::new(),
    };
    let m = Material {
        base_color_texture: Some(TextureRef {
            image: 0,
            texcoord: 0,
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::MirroredRepeat,
            filter: Filter::Nearest,
            min_filter: MinFilter::Nearest,
            transform: UvTransform::IDENTITY,
        }),
        ..Material::default()
    };
    let (positions, indices) = rectangle(-1.0, -1.0, 1.0, 1.0);
    // uv (0, 0) at the top-left corner (NDC y = +1), (2, 2) at the bottom-right.
    let uvs = [
        Vec2::new(0.0, 2.0),
        Vec2::new(2.0, 2.0),
        Vec2::new(2.0, 0.0),
        Vec2::new(0.0, 0.0),
    ];
    let normals = [Vec3::Z; 4];
    let draw = DrawItem {
        vertices: Vertices::Host {
            positions: &positions,
            normals: Some(&normals),
        },
        uvs: Some(&uvs),
        uvs1: None,
        texture: Some(&image),
        maps: rigblend::raster::MaterialMaps::default(),
        ..item(&positions, &indices, &m)
    };
    let view = View {
        view_proj: Mat4::IDENTITY,
        light_dirs: [Vec3::Z, Vec3::Z],
    };
    let out = render_cpu(&[draw], &view, &settings(8, 8, 1)).unwrap();
    for y in 0..8usize {
        for x in 0..8usize {
            // Pixel centre uv = (x + 0.5) / 4; texel = floor(uv * 2), u repeats, v mirrors.
            let tu = x / 2 % 2;
            let tv_raw = y / 2;
            let tv = if tv_raw < 2 { tv_raw } else { 3 - tv_raw };
            let expected = texels[tv * 2 + tu];
            let px = &out.rgba8[(y * 8 + x) * 4..(y * 8 + x) * 4 + 3];
            assert_eq!(px, &expected[..3], "pixel ({x}, {y})");
        }
    }
}

#[test]
fn invalid_frames_are_typed_errors() {
    let m = Material::default();
    let p = ccw_triangle(0.5);
    let view = identity_view();
    let bad_index = [0u32, 1, 3];
    assert!(matches!(
        render_cpu(&[item(&p, &bad_index, &m)], &view, &settings(4, 4, 1)),
        Err(RenderError::IndexOutOfRange { index: 3, .. })
    ));
    let idx = [0u32, 1, 2];
    assert!(matches!(
        render_cpu(&[item(&p, &idx, &m)], &view, &settings(4, 4, 3)),
        Err(RenderError::InvalidSettings { .. })
    ));
    let short = [Vec3::Z; 2];
    let draw = DrawItem {
        vertices: Vertices::Host {
            positions: &p,
            normals: Some(&short),
        },
        ..item(&p, &idx, &m)
    };
    assert!(matches!(
        render_cpu(&[draw], &view, &settings(4, 4, 1)),
        Err(RenderError::AttributeLength {
            attribute: "normals",
            ..
        })
    ));
}

#[test]
fn reused_renderer_gives_the_same_frame() {
    let m = material(Vec4::new(0.3, 0.6, 0.9, 1.0), false);
    let p = ccw_triangle(0.4);
    let idx = [0u32, 1, 2];
    let items = [item(&p, &idx, &m)];
    let mut renderer = CpuRenderer::new();
    let mut out = RenderOutput::default();
    renderer
        .render(&items, &identity_view(), &settings(16, 8, 4), &mut out)
        .unwrap();
    let first = out.clone();
    renderer
        .render(&items, &identity_view(), &settings(5, 7, 1), &mut out)
        .unwrap();
    renderer
        .render(&items, &identity_view(), &settings(16, 8, 4), &mut out)
        .unwrap();
    assert_eq!(out, first);
}

#[test]
fn encoders_round_trip_and_name_unwritable_paths() {
    let dir = std::env::temp_dir().join(format!("rigblend-raster-rules-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let m = material(Vec4::new(0.9, 0.5, 0.1, 1.0), true);
    let idx = [0u32, 1, 2];
    let frames: Vec<RenderOutput> = (0..3)
        .map(|k| {
            let p = ccw_triangle(0.3 + 0.1 * k as f32).map(|v| v + Vec3::X * 0.1 * k as f32);
            let s = FrameSettings {
                background: Background::Transparent,
                ..settings(12, 10, 2)
            };
            render_cpu(&[item(&p, &idx, &m)], &identity_view(), &s).unwrap()
        })
        .collect();

    let png_path = dir.join("frame.png");
    write_png(&png_path, &frames[0]).unwrap();
    let back = image::open(&png_path).unwrap().to_rgba8();
    assert_eq!(back.as_raw(), &frames[0].rgba8, "PNG is lossless");

    let apng = dir.join("anim.png");
    write_animation(apng.to_str().unwrap(), AnimationFormat::Apng, &frames, 24).unwrap();
    let decoder = png::Decoder::new(std::fs::File::open(&apng).unwrap());
    let reader = decoder.read_info().unwrap();
    let control = reader.info().animation_control.expect("APNG has acTL");
    assert_eq!(control.num_frames, 3);
    let fctl = reader.info().frame_control.expect("APNG has fcTL");
    assert_eq!((fctl.delay_num, fctl.delay_den), (1, 24));

    let gif = dir.join("anim.gif");
    write_animation(gif.to_str().unwrap(), AnimationFormat::Gif, &frames, 25).unwrap();
    use image::AnimationDecoder;
    let decoded = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap()
    .into_frames()
    .collect_frames()
    .unwrap();
    assert_eq!(decoded.len(), 3);
    assert_eq!(decoded[0].delay().numer_denom_ms(), (40, 1));

    let pattern = dir.join("seq_%03d.png");
    write_animation(
        pattern.to_str().unwrap(),
        AnimationFormat::PngSequence,
        &frames,
        30,
    )
    .unwrap();
    assert!(dir.join("seq_000.png").exists() && dir.join("seq_002.png").exists());

    let missing = dir.join("no-such-dir").join("x.png");
    match write_png(&missing, &frames[0]) {
        Err(OutputError::Io { path, .. }) => assert_eq!(path, missing),
        other => panic!("expected an Io error naming the path, got {other:?}"),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The CPU renderer counts the raster budget from its own setups: for random frames
/// (triangles in front of, across and behind the near plane, culled, off-screen) and
/// budgets just below, at and above their work, it fails exactly when
/// `frame_raster_work` passes the budget, with the same figure (the first partial sum
/// above it), and renders otherwise.
#[test]
fn cpu_raster_budget_equals_frame_raster_work() {
    let mut rng = Lcg(0x00b0_d9e7);
    let mut over = 0;
    for case in 0..300 {
        let n = 1 + rng.next() % 40;
        let coordinate = |rng: &mut Lcg| rng.range(-1500, 1500) as f32 / 1000.0;
        let positions: Vec<Vec3> = (0..3 * n)
            .map(|_| {
                let (x, y) = (coordinate(&mut rng), coordinate(&mut rng));
                Vec3::new(x, y, rng.range(-300, 1200) as f32 / 1000.0)
            })
            .collect();
        let indices: Vec<u32> = (0..3 * n).collect();
        let m = material(Vec4::ONE, case % 2 == 0);
        let items = [item(&positions, &indices, &m)];
        let view = identity_view();
        let mut frame = settings(1 + rng.next() % 64, 1 + rng.next() % 64, 1 << (case % 3));
        let work = rigblend::raster::frame_raster_work(&items, &view, &frame, u64::MAX);
        for max in [
            work.saturating_sub(1 + u64::from(rng.next() % 500)),
            work.saturating_sub(1),
            work,
            work + 1,
        ] {
            frame.limits.max_raster_work = max;
            let expected = rigblend::raster::frame_raster_work(&items, &view, &frame, max);
            match render_cpu(&items, &view, &frame) {
                Err(RenderError::RasterWork { work: got, max: m }) => {
                    assert!(
                        expected > max,
                        "case {case}: over budget only when counted so"
                    );
                    assert_eq!((got, m), (expected, max), "case {case}");
                    over += 1;
                }
                Ok(_) => assert!(expected <= max, "case {case}: {expected} > {max} rendered"),
                Err(e) => panic!("case {case}: {e}"),
            }
        }
    }
    assert!(over > 200, "budgets were exceeded: {over}");
}
