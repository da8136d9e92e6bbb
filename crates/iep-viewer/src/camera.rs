//! The orbit camera the three views share.

use glam::{Mat4, Vec3};

/// An orbit camera around `target`, Z up (anny's and iep's body frame: bodies face −Y).
///
/// ```
/// use iep_viewer::camera::OrbitCamera;
/// use glam::Vec3;
/// let camera = OrbitCamera::fit(Vec3::splat(-1.0), Vec3::splat(1.0), 1.0);
/// assert_eq!(camera.target, Vec3::ZERO);
/// // Seen from the front: the eye is on −Y.
/// assert!(camera.eye().y < 0.0 && camera.eye().x.abs() < 1e-6);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// The point orbited.
    pub target: Vec3,
    /// Distance from the eye to the target.
    pub distance: f32,
    /// Rotation about Z, radians (0: looking along +Y).
    pub yaw: f32,
    /// Elevation, radians, within ±89°.
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

const MAX_PITCH: f32 = 89.0 * std::f32::consts::PI / 180.0;

impl OrbitCamera {
    /// A front view (along +Y, Z up) that frames the box `min..max` in a view of this aspect
    /// ratio (width / height): its height within the vertical angle, its width within the
    /// horizontal one, with a margin.
    pub fn fit(min: Vec3, max: Vec3, aspect: f32) -> Self {
        let fov_y = 35f32.to_radians();
        let half = ((max - min) / 2.0).max(Vec3::splat(1e-6));
        let tan_v = (fov_y / 2.0).tan();
        let tan_h = tan_v * aspect.max(1e-3);
        OrbitCamera {
            target: (min + max) / 2.0,
            distance: (half.z / tan_v).max(half.x / tan_h) * 1.12 + half.y,
            yaw: 0.0,
            pitch: 5f32.to_radians(),
            fov_y,
        }
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(sy * cp, -cy * cp, sp)
    }

    /// Turns by a drag of `dx`, `dy` pixels.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Zooms by `steps` scroll steps (positive: closer).
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * (-steps * 0.1).exp()).max(1e-4);
    }

    /// Moves the target by a drag of `dx`, `dy` pixels in a view `height` pixels tall.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let forward = (self.target - self.eye()).normalize();
        let right = forward.cross(Vec3::Z).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let per_pixel = 2.0 * self.distance * (self.fov_y / 2.0).tan() / height.max(1.0);
        self.target += (-dx * right + dy * up) * per_pixel;
    }

    /// World to clip space (WebGPU depth 0..1) for a view of this aspect ratio.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        let near = self.distance * 0.01;
        let far = self.distance * 10.0;
        let projection =
            glam::camera::rh::proj::directx::perspective(self.fov_y, aspect.max(1e-3), near, far);
        projection * glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fitted_box_is_inside_the_frustum() {
        let (min, max) = (Vec3::new(-0.3, -0.2, 0.0), Vec3::new(0.3, 0.2, 1.8));
        for aspect in [0.4, 1.0, 2.5] {
            let camera = OrbitCamera::fit(min, max, aspect);
            let m = camera.view_projection(aspect);
            for i in 0..8 {
                let corner = Vec3::new(
                    if i & 1 == 0 { min.x } else { max.x },
                    if i & 2 == 0 { min.y } else { max.y },
                    if i & 4 == 0 { min.z } else { max.z },
                );
                let clip = m * corner.extend(1.0);
                let ndc = clip.truncate() / clip.w;
                assert!(ndc.x.abs() < 1.0 && ndc.y.abs() < 1.0, "{corner} → {ndc}");
                assert!((0.0..1.0).contains(&ndc.z));
            }
        }
    }

    #[test]
    fn orbit_keeps_the_distance_and_pan_moves_the_target() {
        let mut camera = OrbitCamera::fit(Vec3::ZERO, Vec3::ONE, 1.0);
        let d = camera.eye().distance(camera.target);
        camera.orbit(120.0, -40.0);
        assert!((camera.eye().distance(camera.target) - d).abs() < 1e-4);
        camera.orbit(0.0, 1e6);
        assert!(camera.pitch <= MAX_PITCH);
        let before = camera.target;
        camera.pan(10.0, 0.0, 100.0);
        assert!(camera.target.distance(before) > 0.0);
        let far = camera.distance;
        camera.zoom(1.0);
        assert!(camera.distance < far);
    }
}
