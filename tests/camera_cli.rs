//! `rigblend render --camera N` end to end: a tiny glTF written by the test (one coloured
//! quad, a perspective and an orthographic camera on nodes at known places) is rendered
//! through each camera, and the quad's coverage in the PNG is compared with where the
//! camera math puts it. Also: bad camera indices are one-line errors with status 2, and the
//! GPU backend writes the same bytes as the CPU one (when an adapter exists).
//!
//! The scene (metres, +Y up):
//!
//! ```text
//!   quad: x ∈ [0, 2], y ∈ [0, 1], z = 0, facing +Z, base colour (0.9, 0.2, 0.1)
//!   camera 0: perspective, yfov = 2·atan(1/2), node at (0, 0, 4), no rotation
//!   camera 1: orthographic, xmag = 2, ymag = 1, node at (0.5, 0, 3), rolled +90° about Z
//! ```
//!
//! Every render is 64×64 with ssaa 1 and a transparent background, so a pixel is covered
//! exactly when its alpha is 255 (and empty when it is 0).

mod support;

use std::path::{Path, PathBuf};
use std::process::Output;

const SIZE: u32 = 64;

/// Standard base64 (RFC 4648, with padding), enough for a data URI.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(char::from(ALPHABET[(n >> (18 - 6 * k)) as usize & 63]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The quad's buffer: 4 positions, 4 normals (f32 × 3 each), then 6 u16 indices.
fn quad_buffer() -> Vec<u8> {
    let positions: [[f32; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [2.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let mut bytes = Vec::new();
    for p in positions {
        bytes.extend(p.iter().flat_map(|c| c.to_le_bytes()));
    }
    for _ in 0..4 {
        bytes.extend([0.0f32, 0.0, 1.0].iter().flat_map(|c| c.to_le_bytes()));
    }
    // Counter-clockwise seen from +Z (glTF front faces).
    for i in [0u16, 1, 2, 0, 2, 3] {
        bytes.extend(i.to_le_bytes());
    }
    bytes
}

/// The glTF JSON of the scene above; without cameras when `with_cameras` is false.
fn scene_json(with_cameras: bool) -> String {
    let buffer = quad_buffer();
    let (cameras, camera_nodes, scene_nodes) = if with_cameras {
        (
            r#""cameras": [
                {"type": "perspective",
                 "perspective": {"yfov": 0.9272952, "aspectRatio": 1.0, "znear": 0.1, "zfar": 100.0}},
                {"type": "orthographic",
                 "orthographic": {"xmag": 2.0, "ymag": 1.0, "znear": 0.5, "zfar": 10.0}}
            ],"#,
            r#",
                {"camera": 0, "translation": [0.0, 0.0, 4.0]},
                {"camera": 1, "translation": [0.5, 0.0, 3.0],
                 "rotation": [0.0, 0.0, 0.70710677, 0.70710677]}"#,
            "[0, 1, 2]",
        )
    } else {
        ("", "", "[0]")
    };
    format!(
        r#"{{
  "asset": {{"version": "2.0", "generator": "rigblend tests/camera_cli.rs"}},
  "scene": 0,
  "scenes": [{{"nodes": {scene_nodes}}}],
  {cameras}
  "nodes": [
    {{"mesh": 0}}{camera_nodes}
  ],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "indices": 2, "material": 0}}]}}],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0.9, 0.2, 0.1, 1.0], "metallicFactor": 0.0}}}}],
  "buffers": [{{"byteLength": {len}, "uri": "data:application/octet-stream;base64,{data}"}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 96, "byteStride": 12, "target": 34962}},
    {{"buffer": 0, "byteOffset": 96, "byteLength": 12, "target": 34963}}
  ],
  "accessors": [
    {{"bufferView": 0, "byteOffset": 0, "componentType": 5126, "count": 4, "type": "VEC3",
      "min": [0.0, 0.0, 0.0], "max": [2.0, 1.0, 0.0]}},
    {{"bufferView": 0, "byteOffset": 48, "componentType": 5126, "count": 4, "type": "VEC3"}},
    {{"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ]
}}"#,
        len = buffer.len(),
        data = base64(&buffer),
    )
}

/// A scratch directory holding `quad.gltf` (with cameras) and `bare.gltf` (without).
fn scene_dir(name: &str) -> PathBuf {
    let dir = support::scratch_dir(name);
    std::fs::write(dir.join("quad.gltf"), scene_json(true)).unwrap();
    std::fs::write(dir.join("bare.gltf"), scene_json(false)).unwrap();
    dir
}

/// Runs `rigblend render ARGS` in `dir`.
fn render(dir: &Path, args: &[&str]) -> Output {
    support::run_render(dir, args)
}

/// Renders `quad.gltf` through camera `camera` on `backend` into `dir/<out>`.
fn render_camera(dir: &Path, camera: usize, backend: &str, out: &str) {
    let camera = camera.to_string();
    let size = format!("{SIZE}x{SIZE}");
    let args = [
        "quad.gltf",
        "--camera",
        &camera,
        "-o",
        out,
        "--size",
        &size,
        "--ssaa",
        "1",
        "--background",
        "transparent",
        "--backend",
        backend,
    ];
    let output = render(dir, &args);
    support::assert_success(&output, &format!("render {args:?}"));
}

/// Decodes an RGBA8 PNG: width, height, bytes.
fn read_rgba(path: &Path) -> (u32, u32, Vec<u8>) {
    let (w, h, format, bytes) = support::read_png(path);
    assert_eq!(
        format,
        (png::ColorType::Rgba, png::BitDepth::Eight),
        "{}: a transparent background is written as RGBA8",
        path.display()
    );
    (w, h, bytes)
}

/// Where the quad landed: the covered pixels' bounding box (column and row ranges, end
/// exclusive) and count.
#[derive(Debug)]
struct Coverage {
    columns: (u32, u32),
    rows: (u32, u32),
    count: u32,
}

/// The covered pixels of a 64×64 render, checking that every pixel is either fully empty or
/// fully covered (ssaa 1) and that covered ones show the quad's red base colour.
fn coverage(path: &Path) -> Coverage {
    let (w, h, rgba) = read_rgba(path);
    assert_eq!((w, h), (SIZE, SIZE), "{}", path.display());
    let mut cov = Coverage {
        columns: (u32::MAX, 0),
        rows: (u32::MAX, 0),
        count: 0,
    };
    for (i, px) in rgba.chunks_exact(4).enumerate() {
        let (x, y) = (i as u32 % w, i as u32 / w);
        match px[3] {
            0 => assert_eq!(&px[..3], &[0, 0, 0], "empty pixel ({x}, {y}) has colour"),
            255 => {
                assert!(
                    px[0] > px[1] && px[0] > px[2],
                    "pixel ({x}, {y}) = {px:?} is not the quad's red"
                );
                cov.columns = (cov.columns.0.min(x), cov.columns.1.max(x + 1));
                cov.rows = (cov.rows.0.min(y), cov.rows.1.max(y + 1));
                cov.count += 1;
            }
            a => panic!("pixel ({x}, {y}) has partial alpha {a} at ssaa 1"),
        }
    }
    cov
}

/// Asserts the coverage is the screen rectangle `[x0, x1) × [y0, y1)` (pixel edges, from
/// the camera math) within one pixel on each side, and filled.
fn assert_rectangle(cov: &Coverage, (x0, x1): (u32, u32), (y0, y1): (u32, u32), what: &str) {
    let near = |got: u32, want: u32| got.abs_diff(want) <= 1;
    assert!(
        near(cov.columns.0, x0)
            && near(cov.columns.1, x1)
            && near(cov.rows.0, y0)
            && near(cov.rows.1, y1),
        "{what}: covered {cov:?}, expected columns {x0}..{x1} and rows {y0}..{y1}"
    );
    let box_area = (cov.columns.1 - cov.columns.0) * (cov.rows.1 - cov.rows.0);
    assert_eq!(
        cov.count, box_area,
        "{what}: the rectangle has holes: {cov:?}"
    );
}

#[test]
fn perspective_camera_puts_the_quad_where_the_projection_says() {
    let dir = scene_dir("camera_cli_perspective");
    render_camera(&dir, 0, "cpu", "persp.png");
    // tan(yfov / 2) = 1/2 at distance 4: x_ndc = x / 2, y_ndc = y / 2. The quad spans
    // x_ndc ∈ [0, 1] → columns 32..64 and y_ndc ∈ [0, 1/2] → rows 16..32 (y grows down).
    let cov = coverage(&dir.join("persp.png"));
    assert_rectangle(&cov, (32, 64), (16, 32), "perspective camera 0");
}

#[test]
fn orthographic_camera_follows_the_node_rotation_and_the_aspect_rule() {
    let dir = scene_dir("camera_cli_orthographic");
    render_camera(&dir, 1, "cpu", "ortho.png");
    // Rolled +90° about Z, the camera's right is world +Y and its up world −X, so relative
    // to the eye (0.5, 0, 3): u = y ∈ [0, 1], v = 0.5 − x ∈ [−1.5, 0.5]. A square frame
    // keeps the ±xmag = ±2 half width and widens the half height from ymag = 1 to 2:
    // x_ndc = u / 2 ∈ [0, 1/2] → columns 32..48, y_ndc = v / 2 ∈ [−3/4, 1/4] → rows 24..56.
    let cov = coverage(&dir.join("ortho.png"));
    assert_rectangle(&cov, (32, 48), (24, 56), "orthographic camera 1");
}

#[test]
fn bad_camera_choices_are_one_line_and_status_2() {
    let dir = scene_dir("camera_cli_errors");
    let cases: &[(&str, &str, &str)] = &[
        ("quad.gltf", "5", "--camera 5"),
        ("bare.gltf", "0", "--camera 0"),
    ];
    for &(file, camera, expected) in cases {
        let out = render(&dir, &[file, "--camera", camera, "--size", "8x8"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{file} --camera {camera}: stderr {stderr}"
        );
        assert_eq!(
            stderr.trim_end().lines().count(),
            1,
            "{file} --camera {camera}: not one line: {stderr:?}"
        );
        assert!(
            stderr.contains(expected),
            "{file} --camera {camera}: {stderr:?} does not name {expected:?}"
        );
        let written: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n.to_string_lossy().ends_with(".png"))
            .collect();
        assert!(written.is_empty(), "an image was written: {written:?}");
    }
}

#[test]
fn gpu_backend_writes_the_same_bytes_through_both_cameras() {
    if let Err(e) = rigblend::gpu::GpuContext::new_blocking() {
        assert!(
            !rigblend::gpu::gpu_required(),
            "RIGBLEND_REQUIRE_GPU=1 but {e}"
        );
        eprintln!("skipping: {e}");
        return;
    }
    let dir = scene_dir("camera_cli_backends");
    for camera in [0, 1] {
        let cpu = format!("cpu{camera}.png");
        let gpu = format!("gpu{camera}.png");
        render_camera(&dir, camera, "cpu", &cpu);
        render_camera(&dir, camera, "gpu", &gpu);
        let cpu_bytes = std::fs::read(dir.join(&cpu)).unwrap();
        let gpu_bytes = std::fs::read(dir.join(&gpu)).unwrap();
        assert!(
            cpu_bytes == gpu_bytes,
            "camera {camera}: the GPU backend wrote other bytes than the CPU"
        );
        // Not two identical blank images: the quad is in view.
        assert!(
            coverage(&dir.join(&cpu)).count > 0,
            "camera {camera}: nothing drawn"
        );
    }
}
