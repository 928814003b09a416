//! Cameras: explicit, framed around bounds, or taken from a glTF camera node.

use glam::camera::rh::proj::directx;
use glam::camera::rh::view::look_at_mat4;
use glam::{Mat4, Vec3};

use super::shade::{FILL_LIGHT_CAMERA, KEY_LIGHT_CAMERA};
use super::{RenderError, View};

/// An axis-aligned bounding box in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Minimum corner.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
}

impl Aabb {
    /// The empty box (`min = +∞`, `max = −∞`): the identity of [`Aabb::union`].
    pub const EMPTY: Self = Self {
        min: Vec3::INFINITY,
        max: Vec3::NEG_INFINITY,
    };

    /// The bounds of `points` ([`Aabb::EMPTY`] for none).
    #[must_use]
    pub fn from_points(points: &[Vec3]) -> Self {
        points.iter().fold(Self::EMPTY, |b, &p| b.including(p))
    }

    /// The union of `boxes` ([`Aabb::EMPTY`] for none), e.g. per-frame bounds over a clip.
    #[must_use]
    pub fn from_boxes(boxes: &[Aabb]) -> Self {
        boxes.iter().fold(Self::EMPTY, |a, &b| a.union(b))
    }

    /// The bounds grown to contain `p`.
    #[must_use]
    pub fn including(self, p: Vec3) -> Self {
        Self {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The bounds of both boxes.
    #[must_use]
    pub fn union(self, other: Self) -> Self {
        Self {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Whether the box contains no point.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        !(self.min.cmple(self.max).all())
    }

    /// The centre.
    #[must_use]
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Radius of the bounding sphere about the centre: half the diagonal.
    #[must_use]
    pub fn radius(&self) -> f32 {
        0.5 * (self.max - self.min).length()
    }
}

/// How [`Camera::frame`] places the camera. Angles in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Framing {
    /// Rotation of the viewing direction about +Y, from +Z towards +X (default 30°).
    pub yaw_deg: f32,
    /// Elevation above the horizontal plane (default 15°), clamped to ±89°.
    pub pitch_deg: f32,
    /// Vertical field of view (default 40°).
    pub fov_y_deg: f32,
    /// Distance from the bounds centre to the eye; `None` fits the bounding sphere.
    pub distance: Option<f32>,
    /// How much larger than the bounding sphere the view is fitted (default 1.1).
    pub margin: f32,
}

impl Default for Framing {
    fn default() -> Self {
        Self {
            yaw_deg: 30.0,
            pitch_deg: 15.0,
            fov_y_deg: 40.0,
            distance: None,
            margin: 1.1,
        }
    }
}

/// How a [`Camera`] projects camera space onto the frame. Both kinds fix the vertical
/// extent; the horizontal extent follows the frame's aspect ratio (square pixels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Perspective: `directx::perspective(fov_y, W / H, near, far)`.
    Perspective {
        /// Vertical field of view in radians, in (0, π).
        fov_y: f32,
    },
    /// Orthographic: `directx::orthographic(−h·W/H, h·W/H, −h, h, near, far)` with
    /// `h = half_height`, so `c.w = 1` and depth is linear in the view distance.
    Orthographic {
        /// Half the height of the view volume in world units (> 0).
        half_height: f32,
    },
}

/// A look-at camera with a perspective or orthographic [`Projection`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up direction for `look_at_rh` (+Y for framed cameras; a glTF camera's own +Y).
    pub up: Vec3,
    /// The projection and its vertical extent.
    pub projection: Projection,
    /// Near plane distance (> 0 for perspective, ≥ 0 for orthographic).
    pub near: f32,
    /// Far plane distance, or `None` for an infinite far plane (perspective only).
    pub far: Option<f32>,
}

impl Camera {
    /// The world-to-camera matrix `look_at_rh(eye, target, up)`.
    #[must_use]
    pub fn view_matrix(&self) -> Mat4 {
        look_at_mat4(self.eye, self.target, self.up)
    }

    /// The frame's [`View`] for an output of `width × height` (the aspect ratio; the
    /// supersampling factor cancels): `projection * look_at_rh(eye, target, up)` and the two
    /// lights turned from camera space into world space. The projection (depth range
    /// [0, 1], NDC y up) is `perspective_rh(fov_y, width / height, near, far)` or
    /// `orthographic_rh(−h·a, h·a, −h, h, near, far)` with `h = half_height`, `a = width /
    /// height`; see [`Projection`].
    ///
    /// # Errors
    /// [`RenderError::InvalidCamera`] for a non-finite or degenerate setup (eye at target,
    /// up parallel to the view direction, fov outside (0, π), half height ≤ 0, near ≤ 0
    /// (< 0 for orthographic), far ≤ near, no far plane for orthographic, zero size).
    pub fn view(&self, width: u32, height: u32) -> Result<View, RenderError> {
        let invalid = |what, value| Err(RenderError::InvalidCamera { what, value });
        if width == 0 || height == 0 {
            return invalid("aspect", 0.0);
        }
        let aspect = width as f32 / height as f32;
        let near_ok = match self.projection {
            Projection::Perspective { fov_y } => {
                if !(fov_y > 0.0 && fov_y < std::f32::consts::PI) {
                    return invalid("fov_y", fov_y);
                }
                self.near > 0.0
            }
            Projection::Orthographic { half_height } => {
                if !(half_height > 0.0 && half_height.is_finite()) {
                    return invalid("half_height", half_height);
                }
                // A parallel projection has no centre to divide by, so a near plane
                // through the eye is fine (glTF allows `znear = 0` here).
                self.near >= 0.0
            }
        };
        if !(near_ok && self.near.is_finite()) {
            return invalid("near", self.near);
        }
        if let Some(far) = self.far {
            if !(far > self.near && far.is_finite()) {
                return invalid("far", far);
            }
        }
        let forward = self.target - self.eye;
        if !(forward.is_finite() && self.up.is_finite()) || forward.length_squared() == 0.0 {
            return invalid("eye-target distance", forward.length());
        }
        let side = forward.cross(self.up).length() / (forward.length() * self.up.length());
        if side.is_nan() || side <= 1e-6 {
            return invalid("up-forward sine", side);
        }
        let view = self.view_matrix();
        let projection = match (self.projection, self.far) {
            (Projection::Perspective { fov_y }, Some(far)) => {
                directx::perspective(fov_y, aspect, self.near, far)
            }
            (Projection::Perspective { fov_y }, None) => {
                directx::perspective_infinite(fov_y, aspect, self.near)
            }
            // Depth is linear in the view distance, so it needs a far plane.
            (Projection::Orthographic { .. }, None) => return invalid("far", f32::INFINITY),
            (Projection::Orthographic { half_height }, Some(far)) => {
                let half_width = half_height * aspect;
                directx::orthographic(
                    -half_width,
                    half_width,
                    -half_height,
                    half_height,
                    self.near,
                    far,
                )
            }
        };
        // The view matrix is rigid: its inverse turns camera-space directions into world.
        let camera_to_world = view.inverse();
        let light = |l: Vec3| camera_to_world.transform_vector3(l.normalize()).normalize();
        Ok(View {
            view_proj: projection * view,
            light_dirs: [light(KEY_LIGHT_CAMERA), light(FILL_LIGHT_CAMERA)],
        })
    }

    /// A camera looking at the centre of `bounds` from the framing's yaw and pitch, at a
    /// distance where the bounding sphere (times the margin) fits both the vertical and the
    /// horizontal field of view of a `width × height` frame, unless the framing gives the
    /// distance. Near and far enclose the sphere: `far = d + r·margin`, `near = max(d −
    /// r·margin, (d + r·margin) / 1000)`.
    ///
    /// # Errors
    /// [`RenderError::InvalidBounds`] for empty or non-finite bounds,
    /// [`RenderError::InvalidCamera`] for an unusable fov, margin, distance or frame size.
    pub fn frame(
        bounds: &Aabb,
        framing: &Framing,
        width: u32,
        height: u32,
    ) -> Result<Camera, RenderError> {
        if bounds.is_empty() {
            return Err(RenderError::InvalidBounds {
                reason: "no points",
            });
        }
        if !(bounds.min.is_finite() && bounds.max.is_finite()) {
            return Err(RenderError::InvalidBounds {
                reason: "not finite",
            });
        }
        let invalid = |what, value| Err(RenderError::InvalidCamera { what, value });
        if width == 0 || height == 0 {
            return invalid("aspect", 0.0);
        }
        let fov_y = framing.fov_y_deg.to_radians();
        if !(fov_y > 0.0 && fov_y < std::f32::consts::PI) {
            return invalid("fov_y_deg", framing.fov_y_deg);
        }
        if !(framing.margin >= 1.0 && framing.margin.is_finite()) {
            return invalid("margin", framing.margin);
        }
        if !(framing.yaw_deg.is_finite() && framing.pitch_deg.is_finite()) {
            return invalid("yaw/pitch", framing.yaw_deg + framing.pitch_deg);
        }
        let center = bounds.center();
        // A single point still gets a tiny sphere so the camera has a distance to stand at.
        let scale = center.abs().max_element().max(1.0);
        let radius = bounds.radius().max(scale * 1e-4) * framing.margin;
        let aspect = width as f32 / height as f32;
        let half_fov_x = ((fov_y * 0.5).tan() * aspect).atan();
        let half_fov = (fov_y * 0.5).min(half_fov_x);
        let distance = match framing.distance {
            Some(d) if d > 0.0 && d.is_finite() => d,
            Some(d) => return invalid("distance", d),
            None => radius / half_fov.sin(),
        };
        let yaw = framing.yaw_deg.to_radians();
        let pitch = framing.pitch_deg.clamp(-89.0, 89.0).to_radians();
        let towards_eye = Vec3::new(
            pitch.cos() * yaw.sin(),
            pitch.sin(),
            pitch.cos() * yaw.cos(),
        );
        let far = distance + radius;
        Ok(Camera {
            eye: center + distance * towards_eye,
            target: center,
            up: Vec3::Y,
            projection: Projection::Perspective { fov_y },
            near: (distance - radius).max(far / 1000.0),
            far: Some(far),
        })
    }

    /// The camera of a glTF camera node with world matrix `world` (the camera looks down
    /// its local −Z with +Y up), for a frame of aspect ratio `aspect` (width / height).
    ///
    /// Both kinds keep the authored view inside the frame and add room on the axis where
    /// the frame is relatively wider, so pixels stay square:
    ///
    /// - perspective: `yfov` is kept, unless the file gives an aspect ratio wider than the
    ///   frame's; then the vertical field of view is widened so that the authored
    ///   horizontal extent stays in view;
    /// - orthographic: the rectangle `±xmag × ±ymag` stays in view, so the half height is
    ///   `max(ymag, xmag / aspect)` (and the half width `half_height · aspect`). When the
    ///   frame's aspect is `xmag / ymag` this is exactly the glTF 2.0 orthographic matrix
    ///   (with depth mapped to [0, 1]). Some viewers (the Khronos sample viewer among them)
    ///   use `xmag` and `ymag` as they are whatever the canvas, which stretches the image
    ///   when the aspects differ; we widen instead, as the perspective rule does.
    ///
    /// # Errors
    /// [`RenderError::InvalidCamera`] for unusable parameters (non-positive or non-finite
    /// `xmag`/`ymag`/aspect; near and far are checked by [`Camera::view`]) or a degenerate
    /// matrix.
    pub fn from_gltf(
        camera: &crate::scene::Camera,
        world: Mat4,
        aspect: f32,
    ) -> Result<Camera, RenderError> {
        let invalid = |what, value| Err(RenderError::InvalidCamera { what, value });
        if !(aspect > 0.0 && aspect.is_finite()) {
            return invalid("aspect", aspect);
        }
        let (projection, near, far) = match *camera {
            crate::scene::Camera::Perspective {
                yfov,
                aspect: file_aspect,
                znear,
                zfar,
            } => {
                let mut fov_y = yfov;
                if let Some(file_aspect) = file_aspect.filter(|&a| a > aspect && a.is_finite()) {
                    fov_y = 2.0 * ((yfov * 0.5).tan() * file_aspect / aspect).atan();
                }
                (Projection::Perspective { fov_y }, znear, zfar)
            }
            crate::scene::Camera::Orthographic {
                xmag,
                ymag,
                znear,
                zfar,
            } => {
                // glTF says xmag and ymag must not be zero and should not be negative; a
                // negative one would mirror the image, so both are refused.
                if !(xmag > 0.0 && xmag.is_finite()) {
                    return invalid("xmag", xmag);
                }
                if !(ymag > 0.0 && ymag.is_finite()) {
                    return invalid("ymag", ymag);
                }
                let half_height = ymag.max(xmag / aspect);
                (Projection::Orthographic { half_height }, znear, Some(zfar))
            }
        };
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(Vec3::NEG_Z);
        let up = world.transform_vector3(Vec3::Y);
        if !(forward.length_squared() > 0.0 && forward.is_finite()) {
            return invalid("camera forward length", forward.length());
        }
        Ok(Camera {
            eye,
            target: eye + forward.normalize(),
            up,
            projection,
            near,
            far,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    #[test]
    fn framed_bounds_project_inside_the_frame() {
        let bounds = Aabb::from_points(&[Vec3::new(-1.0, 0.0, -0.5), Vec3::new(1.0, 3.0, 0.5)]);
        for (w, h) in [(512, 512), (800, 300), (300, 800)] {
            let cam = Camera::frame(&bounds, &Framing::default(), w, h).unwrap();
            let view = cam.view(w, h).unwrap();
            for corner in 0..8 {
                let p = Vec3::new(
                    if corner & 1 == 0 {
                        bounds.min.x
                    } else {
                        bounds.max.x
                    },
                    if corner & 2 == 0 {
                        bounds.min.y
                    } else {
                        bounds.max.y
                    },
                    if corner & 4 == 0 {
                        bounds.min.z
                    } else {
                        bounds.max.z
                    },
                );
                let c = view.view_proj * p.extend(1.0);
                let ndc = c.truncate() / c.w;
                assert!(c.w > 0.0, "corner {corner} behind the camera");
                assert!(
                    ndc.x.abs() < 1.0 && ndc.y.abs() < 1.0,
                    "{w}x{h} corner {corner}: {ndc}"
                );
                assert!(
                    ndc.z > 0.0 && ndc.z < 1.0,
                    "corner {corner} depth {}",
                    ndc.z
                );
            }
        }
    }

    #[test]
    fn default_framing_looks_from_front_right_and_above() {
        let bounds = Aabb::from_points(&[Vec3::splat(-1.0), Vec3::splat(1.0)]);
        let cam = Camera::frame(&bounds, &Framing::default(), 1, 1).unwrap();
        assert!(cam.eye.x > 0.0 && cam.eye.y > 0.0 && cam.eye.z > cam.eye.x);
    }

    #[test]
    fn lights_are_camera_relative() {
        let cam = Camera {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection: Projection::Perspective { fov_y: 1.0 },
            near: 0.1,
            far: Some(10.0),
        };
        // Looking down −Z from +Z: camera space equals world space.
        let view = cam.view(1, 1).unwrap();
        assert!((view.light_dirs[0] - KEY_LIGHT_CAMERA.normalize()).length() < 1e-6);
        let turned = Camera {
            eye: Vec3::new(5.0, 0.0, 0.0),
            ..cam
        };
        // Looking down −X: camera +Z (towards the viewer) is world +X.
        let view = turned.view(1, 1).unwrap();
        let expected = Vec3::new(0.6, 0.7, -0.4).normalize();
        assert!(
            (view.light_dirs[0] - expected).length() < 1e-6,
            "{}",
            view.light_dirs[0]
        );
    }

    #[test]
    fn gltf_camera_looks_down_local_negative_z() {
        let gltf = crate::scene::Camera::Perspective {
            yfov: 0.8,
            aspect: None,
            znear: 0.1,
            zfar: None,
        };
        let world = Mat4::from_translation(Vec3::new(0.0, 1.0, 4.0));
        let cam = Camera::from_gltf(&gltf, world, 1.5).unwrap();
        let view = cam.view(3, 2).unwrap();
        let c = view.view_proj * Vec4::new(0.0, 1.0, 0.0, 1.0);
        assert!(c.w > 0.0 && (c.x / c.w).abs() < 1e-6 && (c.y / c.w).abs() < 1e-6);
    }

    /// `view_proj * p` for a point, checked to be an orthographic clip position (`w = 1`).
    fn ortho_clip(view: &View, p: Vec3) -> Vec3 {
        let c = view.view_proj * p.extend(1.0);
        assert!((c.w - 1.0).abs() < 1e-6, "orthographic w = {} at {p}", c.w);
        c.truncate()
    }

    fn assert_close(got: Vec3, want: Vec3, what: &str) {
        assert!(
            (got - want).abs().max_element() < 1e-5,
            "{what}: {got} vs {want}"
        );
    }

    #[test]
    fn gltf_orthographic_matches_the_spec_matrix_with_unit_depth() {
        // Eye at z = 5 looking down −Z; frame aspect = xmag / ymag, so no widening.
        let gltf = crate::scene::Camera::Orthographic {
            xmag: 3.0,
            ymag: 2.0,
            znear: 1.0,
            zfar: 11.0,
        };
        let world = Mat4::from_translation(Vec3::new(0.0, 0.0, 5.0));
        let view = Camera::from_gltf(&gltf, world, 1.5)
            .unwrap()
            .view(300, 200)
            .unwrap();
        // x / xmag, y / ymag, depth (d − znear) / (zfar − znear) for view distance d.
        assert_close(
            ortho_clip(&view, Vec3::new(3.0, 2.0, 0.0)),
            Vec3::new(1.0, 1.0, 0.4),
            "corner",
        );
        assert_close(
            ortho_clip(&view, Vec3::new(1.5, -1.0, 4.0)),
            Vec3::new(0.5, -0.5, 0.0),
            "point on the near plane",
        );
        assert_close(
            ortho_clip(&view, Vec3::new(-3.0, 0.5, -6.0)),
            Vec3::new(-1.0, 0.25, 1.0),
            "point on the far plane",
        );
        // Parallel projection: moving along the view axis changes depth only.
        let a = ortho_clip(&view, Vec3::new(0.7, 0.3, 2.0));
        let b = ortho_clip(&view, Vec3::new(0.7, 0.3, -3.0));
        assert_close(a.truncate().extend(0.0), b.truncate().extend(0.0), "x, y");
        assert!(b.z > a.z, "farther is deeper");
    }

    #[test]
    fn gltf_orthographic_widens_to_the_frame_aspect() {
        let gltf = crate::scene::Camera::Orthographic {
            xmag: 3.0,
            ymag: 2.0,
            znear: 0.0,
            zfar: 10.0,
        };
        let world = Mat4::from_translation(Vec3::new(0.0, 0.0, 5.0));
        let corner = Vec3::new(3.0, 2.0, 0.0);
        // Wider frame (2:1): ymag is kept, the half width grows to 4.
        let cam = Camera::from_gltf(&gltf, world, 2.0).unwrap();
        assert_eq!(
            cam.projection,
            Projection::Orthographic { half_height: 2.0 }
        );
        let wide = ortho_clip(&cam.view(200, 100).unwrap(), corner);
        assert_close(wide, Vec3::new(0.75, 1.0, 0.5), "2:1 frame");
        // Square frame: xmag is kept, the half height grows to 3.
        let cam = Camera::from_gltf(&gltf, world, 1.0).unwrap();
        let square = ortho_clip(&cam.view(64, 64).unwrap(), corner);
        assert_close(square, Vec3::new(1.0, 2.0 / 3.0, 0.5), "square frame");
    }

    #[test]
    fn gltf_orthographic_follows_the_node_rotation() {
        // Turned +90° about Y and standing at x = 5: the camera looks down world −X, its
        // right (+X local) is world −Z.
        let world = Mat4::from_rotation_translation(
            glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_2),
            Vec3::new(5.0, 0.0, 0.0),
        );
        let gltf = crate::scene::Camera::Orthographic {
            xmag: 2.0,
            ymag: 2.0,
            znear: 1.0,
            zfar: 9.0,
        };
        let view = Camera::from_gltf(&gltf, world, 1.0)
            .unwrap()
            .view(8, 8)
            .unwrap();
        assert_close(
            ortho_clip(&view, Vec3::new(0.0, 1.0, -1.0)),
            Vec3::new(0.5, 0.5, 0.5),
            "point 5 m ahead",
        );
        // Camera +Z (towards the viewer) is world +X, so the key light turns with it.
        let key = KEY_LIGHT_CAMERA.normalize();
        assert_close(
            view.light_dirs[0],
            Vec3::new(key.z, key.y, -key.x),
            "key light",
        );
    }

    #[test]
    fn perspective_depth_is_zero_at_near_and_one_at_far() {
        let gltf = crate::scene::Camera::Perspective {
            yfov: 0.9,
            aspect: None,
            znear: 0.5,
            zfar: Some(20.0),
        };
        let view = Camera::from_gltf(&gltf, Mat4::IDENTITY, 1.0)
            .unwrap()
            .view(16, 16)
            .unwrap();
        for (z, depth) in [(-0.5, 0.0), (-20.0, 1.0)] {
            let c = view.view_proj * Vec4::new(0.1, -0.1, z, 1.0);
            assert!((c.z / c.w - depth).abs() < 1e-5, "z = {z}: {}", c.z / c.w);
        }
    }

    #[test]
    fn unusable_orthographic_cameras_are_errors() {
        let good = crate::scene::Camera::Orthographic {
            xmag: 1.0,
            ymag: 1.0,
            znear: 0.0,
            zfar: 10.0,
        };
        let world = Mat4::from_translation(Vec3::Z);
        let view_of = |c: crate::scene::Camera| {
            Camera::from_gltf(&c, world, 1.0).and_then(|cam| cam.view(4, 4))
        };
        assert!(view_of(good).is_ok(), "znear = 0 is allowed");
        let with = |xmag, ymag, znear, zfar| crate::scene::Camera::Orthographic {
            xmag,
            ymag,
            znear,
            zfar,
        };
        for (bad, what) in [
            (with(0.0, 1.0, 0.0, 10.0), "xmag"),
            (with(1.0, -1.0, 0.0, 10.0), "ymag"),
            (with(f32::NAN, 1.0, 0.0, 10.0), "xmag"),
            (with(1.0, 1.0, -0.5, 10.0), "near"),
            (with(1.0, 1.0, 2.0, 2.0), "far"),
        ] {
            match view_of(bad) {
                Err(RenderError::InvalidCamera { what: got, .. }) => assert_eq!(got, what),
                other => panic!("{bad:?}: expected InvalidCamera({what}), got {other:?}"),
            }
        }
        let no_far = Camera {
            eye: Vec3::Z,
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection: Projection::Orthographic { half_height: 1.0 },
            near: 0.0,
            far: None,
        };
        assert!(matches!(
            no_far.view(4, 4),
            Err(RenderError::InvalidCamera { what: "far", .. })
        ));
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(Camera::frame(&Aabb::EMPTY, &Framing::default(), 4, 4).is_err());
        let b = Aabb::from_points(&[Vec3::ZERO]);
        let bad_fov = Framing {
            fov_y_deg: 0.0,
            ..Framing::default()
        };
        assert!(Camera::frame(&b, &bad_fov, 4, 4).is_err());
        let point = Camera::frame(&b, &Framing::default(), 4, 4).unwrap();
        assert!(point.view(4, 4).is_ok(), "a single point is still framable");
    }
}
