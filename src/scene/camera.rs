//! The camera: `gluLookAt` and `gluPerspective`, and the viewport that maps normalized device
//! coordinates to pixels.
//!
//! This is the only file that calls glam's camera functions (glam moves and renames them
//! between versions; here they are `glam::camera::rh::view::look_at_mat4` and
//! `glam::camera::rh::proj::opengl::perspective`).

use glam::{Mat4, Vec3};

use crate::model::lighting::Viewer;

/// A validated pinhole camera, as the scene's `[camera]` table.
///
/// # Guarantees
/// Built only through [`Camera::new`]: `eye != target`, `up` is not parallel to the view
/// direction, `0 < fov_y_deg < 180`, `0 < near < far`, every value finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    fov_y_deg: f32,
    near: f32,
    far: f32,
}

/// Why a camera is invalid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CameraError {
    /// `eye` and `target` coincide: no view direction.
    #[error("eye and target are the same point, so there is no view direction")]
    EyeIsTarget,
    /// `up` is zero or parallel to the view direction.
    #[error("up is zero or parallel to the view direction (target - eye)")]
    UpParallel,
    /// The field of view is outside (0, 180) degrees.
    #[error("fov_y must be in (0, 180) degrees")]
    FieldOfView,
    /// `near` is not positive.
    #[error("near must be > 0")]
    Near,
    /// `far` is not beyond `near`.
    #[error("far must be greater than near")]
    Far,
    /// A value is NaN or infinite.
    #[error("camera values must be finite")]
    NotFinite,
}

impl Camera {
    /// Validates and builds a camera.
    pub fn new(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_y_deg: f32,
        near: f32,
        far: f32,
    ) -> Result<Self, CameraError> {
        let finite = eye.is_finite()
            && target.is_finite()
            && up.is_finite()
            && fov_y_deg.is_finite()
            && near.is_finite()
            && far.is_finite();
        if !finite {
            return Err(CameraError::NotFinite);
        }
        let forward = (target - eye)
            .try_normalize()
            .ok_or(CameraError::EyeIsTarget)?;
        let up_unit = up.try_normalize().ok_or(CameraError::UpParallel)?;
        if forward.cross(up_unit).length() < 1e-6 {
            return Err(CameraError::UpParallel);
        }
        if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(CameraError::FieldOfView);
        }
        if near <= 0.0 {
            return Err(CameraError::Near);
        }
        if far <= near {
            return Err(CameraError::Far);
        }
        Ok(Self {
            eye,
            target,
            up: up_unit,
            fov_y_deg,
            near,
            far,
        })
    }

    /// The eye position.
    #[must_use]
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// The point looked at.
    #[must_use]
    pub fn target(&self) -> Vec3 {
        self.target
    }

    /// The unit up vector as given (normalized).
    #[must_use]
    pub fn up(&self) -> Vec3 {
        self.up
    }

    /// Vertical field of view in degrees.
    #[must_use]
    pub fn fov_y_deg(&self) -> f32 {
        self.fov_y_deg
    }

    /// Near clipping distance.
    #[must_use]
    pub fn near(&self) -> f32 {
        self.near
    }

    /// Far clipping distance.
    #[must_use]
    pub fn far(&self) -> f32 {
        self.far
    }

    /// The view matrix (`gluLookAt`): world to right-handed eye space looking down `-Z`.
    #[must_use]
    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up)
    }

    /// The projection matrix (`gluPerspective`) for an image of this aspect ratio
    /// (width / height); OpenGL clip space, NDC depth in `[-1, 1]`.
    #[must_use]
    pub fn projection(&self, aspect: f32) -> Mat4 {
        glam::camera::rh::proj::opengl::perspective(
            self.fov_y_deg.to_radians(),
            aspect,
            self.near,
            self.far,
        )
    }

    /// The camera's unit backward axis (from the target toward the eye, eye space `+Z` in
    /// world coordinates): the view vector of a non-local viewer.
    #[must_use]
    pub fn backward(&self) -> Vec3 {
        (self.eye - self.target).normalize()
    }

    /// The viewer that lighting needs.
    #[must_use]
    pub fn viewer(&self) -> Viewer {
        Viewer {
            eye: self.eye,
            backward: self.backward(),
        }
    }
}

/// The world point a pixel sees at a given depth, for per-pixel shading: the point of
/// pixel `(px, py)` (pixel coordinates, centers at +0.5) whose clip-space `w` is `w` is
/// `eye + w * (d0 + dx * px + dy * py)`.
///
/// Exact for `gluPerspective`: `w = -z_eye`, and the eye-space point at NDC `(x, y)` is
/// `(x w / P00, y w / P11, -w)`. So a triangle's world position needs no interpolated plane
/// of its own: the rasterizer's perspective-correct `w` (from the `1/w` plane) and the pixel
/// fix it, and a segment of 8 pixels gets its positions with one division however many
/// triangles it shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyeRays {
    /// The eye position.
    pub eye: Vec3,
    /// The ray direction (scaled to `w = 1`) at pixel coordinates `(0, 0)`.
    pub d0: Vec3,
    /// Its change per pixel to the right.
    pub dx: Vec3,
    /// Its change per pixel down.
    pub dy: Vec3,
}

impl EyeRays {
    /// Where the ray through pixel coordinates `(px, py)` meets the plane of triangle `w`
    /// (on either side of the eye); `None` when the ray runs along the plane or the triangle
    /// is degenerate.
    #[must_use]
    pub fn hit_plane(&self, px: f32, py: f32, w: [Vec3; 3]) -> Option<Vec3> {
        let d = self.direction(px, py);
        let n = (w[1] - w[0]).cross(w[2] - w[0]);
        let t = (w[0] - self.eye).dot(n) / d.dot(n);
        t.is_finite().then(|| self.eye + d * t)
    }

    /// The rays of `camera` over `viewport`.
    #[must_use]
    pub fn new(camera: &Camera, viewport: &Viewport) -> Self {
        let inv_view = camera.view().inverse();
        let p = camera.projection(viewport.aspect());
        let right = inv_view.x_axis.truncate();
        let up = inv_view.y_axis.truncate();
        let back = inv_view.z_axis.truncate();
        let (sx, sy) = (1.0 / p.x_axis.x, 1.0 / p.y_axis.y);
        let (w, h) = (viewport.width as f32, viewport.height as f32);
        // NDC x = 2 px / width - 1, y = 1 - 2 py / height.
        Self {
            eye: camera.eye,
            d0: up * sy - right * sx - back,
            dx: right * (2.0 * sx / w),
            dy: up * (-2.0 * sy / h),
        }
    }

    /// The direction (scaled to `w = 1`) through pixel coordinates `(px, py)`.
    #[inline]
    #[must_use]
    pub fn direction(&self, px: f32, py: f32) -> Vec3 {
        self.d0 + self.dx * px + self.dy * py
    }

    /// The world point at pixel coordinates `(px, py)` whose clip `w` is `w`.
    #[inline]
    #[must_use]
    pub fn at(&self, px: f32, py: f32, w: f32) -> Vec3 {
        self.eye + self.direction(px, py) * w
    }
}

/// Maps normalized device coordinates to pixel coordinates of a `width x height` image:
/// `x_px = (x_ndc + 1) / 2 * width`, `y_px = (1 - y_ndc) / 2 * height` (row 0 at the top),
/// `depth = (z_ndc + 1) / 2` in `[0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Viewport {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Viewport {
    /// Pixel position and depth of an NDC point.
    #[must_use]
    pub fn to_screen(&self, ndc: Vec3) -> Vec3 {
        Vec3::new(
            (ndc.x + 1.0) * 0.5 * self.width as f32,
            (1.0 - ndc.y) * 0.5 * self.height as f32,
            (ndc.z + 1.0) * 0.5,
        )
    }

    /// Width / height.
    #[must_use]
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera::new(
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            90.0,
            1.0,
            10.0,
        )
        .unwrap()
    }

    #[test]
    fn eye_rays_find_the_world_point_of_a_pixel_and_its_w() {
        let c = Camera::new(
            Vec3::new(1.0, 2.0, 9.0),
            Vec3::new(-0.5, 0.3, 0.0),
            Vec3::new(0.1, 1.0, 0.0),
            50.0,
            0.5,
            80.0,
        )
        .unwrap();
        let vp = Viewport {
            width: 640,
            height: 360,
        };
        let rays = EyeRays::new(&c, &vp);
        let vp_m = c.projection(vp.aspect()) * c.view();
        for q in [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(-3.0, 1.5, 2.0),
            Vec3::new(2.5, -1.0, -20.0),
        ] {
            let clip = vp_m * q.extend(1.0);
            let s = vp.to_screen(clip.truncate() / clip.w);
            let back = rays.at(s.x, s.y, clip.w);
            assert!(
                (back - q).length() < 1e-4 * (1.0 + q.length()),
                "{q} -> {back}"
            );
        }
    }

    #[test]
    fn look_at_maps_the_target_in_front_of_the_eye() {
        let c = camera();
        let p = c.view().transform_point3(Vec3::ZERO);
        assert!((p - Vec3::new(0.0, 0.0, -5.0)).length() < 1e-6);
        assert_eq!(c.backward(), Vec3::Z);
    }

    #[test]
    fn perspective_maps_near_and_far_to_minus_one_and_one() {
        let c = camera();
        let m = c.projection(1.0) * c.view();
        let near = m.project_point3(Vec3::new(0.0, 0.0, 4.0));
        let far = m.project_point3(Vec3::new(0.0, 0.0, -5.0));
        assert!((near.z + 1.0).abs() < 1e-5 && (far.z - 1.0).abs() < 1e-5);
        // fov 90: the point (1, 1) at distance 1 in front is the top-right corner.
        let corner = m.project_point3(Vec3::new(1.0, 1.0, 4.0));
        assert!((corner.x - 1.0).abs() < 1e-5 && (corner.y - 1.0).abs() < 1e-5);
    }

    #[test]
    fn viewport_puts_row_zero_at_the_top() {
        let vp = Viewport {
            width: 200,
            height: 100,
        };
        assert_eq!(vp.to_screen(Vec3::new(-1.0, 1.0, -1.0)), Vec3::ZERO);
        assert_eq!(
            vp.to_screen(Vec3::new(1.0, -1.0, 1.0)),
            Vec3::new(200.0, 100.0, 1.0)
        );
    }

    #[test]
    fn invalid_cameras_are_rejected() {
        let e = Vec3::Z;
        assert_eq!(
            Camera::new(e, e, Vec3::Y, 45.0, 0.1, 10.0),
            Err(CameraError::EyeIsTarget)
        );
        assert_eq!(
            Camera::new(e, Vec3::ZERO, Vec3::Z, 45.0, 0.1, 10.0),
            Err(CameraError::UpParallel)
        );
        assert_eq!(
            Camera::new(e, Vec3::ZERO, Vec3::ZERO, 45.0, 0.1, 10.0),
            Err(CameraError::UpParallel)
        );
        assert_eq!(
            Camera::new(e, Vec3::ZERO, Vec3::Y, 180.0, 0.1, 10.0),
            Err(CameraError::FieldOfView)
        );
        assert_eq!(
            Camera::new(e, Vec3::ZERO, Vec3::Y, 45.0, 0.0, 10.0),
            Err(CameraError::Near)
        );
        assert_eq!(
            Camera::new(e, Vec3::ZERO, Vec3::Y, 45.0, 1.0, 1.0),
            Err(CameraError::Far)
        );
        assert_eq!(
            Camera::new(e, Vec3::ZERO, Vec3::Y, f32::NAN, 1.0, 2.0),
            Err(CameraError::NotFinite)
        );
    }
}
