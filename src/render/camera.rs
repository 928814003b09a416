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

/// A perspective look-at camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up direction for `look_at_rh` (+Y for framed cameras; a glTF camera's own +Y).
    pub up: Vec3,
    /// Vertical field of view in radians.
    pub fov_y: f32,
    /// Near plane distance (> 0).
    pub near: f32,
    /// Far plane distance, or `None` for an infinite far plane.
    pub far: Option<f32>,
}

impl Camera {
    /// The world-to-camera matrix `look_at_rh(eye, target, up)`.
    #[must_use]
    pub fn view_matrix(&self) -> Mat4 {
        look_at_mat4(self.eye, self.target, self.up)
    }

    /// The frame's [`View`] for an output of `width × height` (the aspect ratio; the
    /// supersampling factor cancels): `perspective_rh(fov_y, width / height, near, far) *
    /// look_at_rh(eye, target, up)` and the two lights turned from camera space into world
    /// space.
    ///
    /// # Errors
    /// [`RenderError::InvalidCamera`] for a non-finite or degenerate setup (eye at target,
    /// up parallel to the view direction, fov outside (0, π), near ≤ 0, far ≤ near, zero
    /// size).
    pub fn view(&self, width: u32, height: u32) -> Result<View, RenderError> {
        let invalid = |what, value| Err(RenderError::InvalidCamera { what, value });
        if width == 0 || height == 0 {
            return invalid("aspect", 0.0);
        }
        let aspect = width as f32 / height as f32;
        if !(self.fov_y > 0.0 && self.fov_y < std::f32::consts::PI) {
            return invalid("fov_y", self.fov_y);
        }
        if !(self.near > 0.0 && self.near.is_finite()) {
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
        let projection = match self.far {
            Some(far) => directx::perspective(self.fov_y, aspect, self.near, far),
            None => directx::perspective_infinite(self.fov_y, aspect, self.near),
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
            fov_y,
            near: (distance - radius).max(far / 1000.0),
            far: Some(far),
        })
    }

    /// The camera of a glTF camera node with world matrix `world` (the camera looks down
    /// its local −Z with +Y up), for a frame of aspect ratio `aspect` (width / height).
    ///
    /// When the file gives an aspect ratio wider than the frame's, the vertical field of
    /// view is widened so that the authored horizontal extent stays in view.
    ///
    /// # Errors
    /// [`RenderError::UnsupportedCamera`] for orthographic cameras (not implemented yet),
    /// [`RenderError::InvalidCamera`] for unusable parameters or a degenerate matrix.
    pub fn from_gltf(
        camera: &crate::anim::Camera,
        world: Mat4,
        aspect: f32,
    ) -> Result<Camera, RenderError> {
        let invalid = |what, value| Err(RenderError::InvalidCamera { what, value });
        let crate::anim::Camera::Perspective {
            yfov,
            aspect: file_aspect,
            znear,
            zfar,
        } = *camera
        else {
            return Err(RenderError::UnsupportedCamera {
                reason: "orthographic cameras are not implemented",
            });
        };
        if !(aspect > 0.0 && aspect.is_finite()) {
            return invalid("aspect", aspect);
        }
        let mut fov_y = yfov;
        if let Some(file_aspect) = file_aspect.filter(|&a| a > aspect && a.is_finite()) {
            fov_y = 2.0 * ((yfov * 0.5).tan() * file_aspect / aspect).atan();
        }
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
            fov_y,
            near: znear,
            far: zfar,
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
            fov_y: 1.0,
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
        let gltf = crate::anim::Camera::Perspective {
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
        let ortho = crate::anim::Camera::Orthographic {
            xmag: 1.0,
            ymag: 1.0,
            znear: 0.1,
            zfar: 10.0,
        };
        assert!(matches!(
            Camera::from_gltf(&ortho, world, 1.0),
            Err(RenderError::UnsupportedCamera { .. })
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
