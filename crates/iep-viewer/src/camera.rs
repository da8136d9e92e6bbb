//! The orbit camera the three views share.

use glam::{Mat3, Mat4, Vec3};

/// An orbit camera around `target`. Its own frame is Z up with the front view along +Y (the
/// canonical body frame: bodies face −Y); `turn` takes world coordinates into it, so that a
/// body of another frame (SMPL's is Y up, facing +Z) is seen standing
/// ([`OrbitCamera::fit_turned`] with the body's [`iep_geom::Frame::rotation`]).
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
    /// From world coordinates into the camera's frame (a rotation).
    pub turn: Mat3,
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
            turn: Mat3::IDENTITY,
        }
    }

    /// [`OrbitCamera::fit`] in a frame that `turn` takes world coordinates into: `min..max`
    /// is the box of the scene's points turned by it (see `Scene::bounds_in`).
    ///
    /// ```
    /// use glam::{Mat3, Vec3};
    /// use iep_viewer::camera::OrbitCamera;
    /// // A world with Y up (SMPL's): its Y is the camera's Z.
    /// let turn = Mat3::from_cols(Vec3::X, -Vec3::Z, Vec3::Y).transpose();
    /// let camera = OrbitCamera::fit_turned(turn, Vec3::splat(-1.0), Vec3::splat(1.0), 1.0);
    /// assert!((camera.up() - Vec3::Y).length() < 1e-6);
    /// assert!(camera.eye().z > 0.0); // the front view looks along −Z: from +Z
    /// ```
    pub fn fit_turned(turn: Mat3, min: Vec3, max: Vec3, aspect: f32) -> Self {
        let camera = OrbitCamera::fit(min, max, aspect);
        OrbitCamera {
            target: turn.transpose() * camera.target,
            turn,
            ..camera
        }
    }

    /// The world's up as the camera sees it.
    pub fn up(&self) -> Vec3 {
        self.turn.transpose() * Vec3::Z
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.turn.transpose() * (self.distance * Vec3::new(sy * cp, -cy * cp, sp))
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
        let right = forward.cross(self.up()).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let per_pixel = 2.0 * self.distance * (self.fov_y / 2.0).tan() / height.max(1.0);
        self.target += (-dx * right + dy * up) * per_pixel;
    }

    /// Looks from the front (along +Y), the side (along −X) or the top (down −Z), keeping the
    /// target and the distance.
    pub fn look_from(&mut self, preset: Preset) {
        (self.yaw, self.pitch) = match preset {
            Preset::Front => (0.0, 5f32.to_radians()),
            Preset::Side => (std::f32::consts::FRAC_PI_2, 5f32.to_radians()),
            Preset::Top => (0.0, MAX_PITCH),
        };
    }

    /// The vertex of `points` under `at` (normalised device coordinates, −1..1 with y up) in a
    /// view of this aspect ratio: of the vertices within `radius` (in the same units) of it,
    /// the nearest to the eye; none if no vertex is that close.
    pub fn pick(&self, aspect: f32, points: &[Vec3], at: glam::Vec2, radius: f32) -> Option<usize> {
        let m = self.view_projection(aspect);
        points
            .iter()
            .enumerate()
            .filter_map(|(i, p)| {
                let clip = m * p.extend(1.0);
                (clip.w > 0.0).then(|| (i, clip.truncate() / clip.w))
            })
            .filter(|(_, ndc)| {
                // Distances in the view's own units: x scaled by the aspect ratio.
                let d = (ndc.truncate() - at) * glam::Vec2::new(aspect, 1.0);
                d.length() <= radius && (0.0..=1.0).contains(&ndc.z)
            })
            .min_by(|a, b| a.1.z.total_cmp(&b.1.z))
            .map(|(i, _)| i)
    }

    /// World to clip space (WebGPU depth 0..1) for a view of this aspect ratio.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        let near = self.distance * 0.01;
        let far = self.distance * 10.0;
        let projection =
            glam::camera::rh::proj::directx::perspective(self.fov_y, aspect.max(1e-3), near, far);
        projection * glam::camera::rh::view::look_at_mat4(self.eye(), self.target, self.up())
    }
}

/// The camera presets of [`OrbitCamera::look_from`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// Along +Y.
    Front,
    /// Along −X.
    Side,
    /// Down −Z.
    Top,
}

impl Preset {
    /// Every preset, in the panel's order.
    pub const ALL: [Preset; 3] = [Preset::Front, Preset::Side, Preset::Top];

    /// The button's word.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Front => "front",
            Preset::Side => "side",
            Preset::Top => "top",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picking_finds_the_vertex_under_the_point_nearest_the_eye() {
        // Two points on the line of sight through the centre, one behind the other, and one
        // off to the side.
        let camera = OrbitCamera::fit(Vec3::splat(-1.0), Vec3::splat(1.0), 1.0);
        let towards_eye = (camera.eye() - camera.target).normalize();
        let points = [
            camera.target - 0.5 * towards_eye,
            camera.target + 0.5 * towards_eye,
            camera.target + Vec3::X,
        ];
        assert_eq!(camera.pick(1.0, &points, glam::Vec2::ZERO, 0.05), Some(1));
        assert_eq!(
            camera.pick(1.0, &points, glam::Vec2::new(0.9, 0.9), 0.05),
            None
        );
        let side = camera.view_projection(1.0) * points[2].extend(1.0);
        let side = (side.truncate() / side.w).truncate();
        assert_eq!(camera.pick(1.0, &points, side, 0.05), Some(2));
    }

    #[test]
    fn presets_look_along_their_axes() {
        let mut camera = OrbitCamera::fit(Vec3::ZERO, Vec3::ONE, 1.0);
        for (preset, axis) in [
            (Preset::Front, Vec3::Y),
            (Preset::Side, -Vec3::X),
            (Preset::Top, -Vec3::Z),
        ] {
            camera.look_from(preset);
            let forward = (camera.target - camera.eye()).normalize();
            assert!(forward.dot(axis) > 0.99, "{preset:?}: {forward}");
        }
    }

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
