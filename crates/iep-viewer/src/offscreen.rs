//! One frame of the three views without a window: `iep-viewer --screenshot`, the tests and the
//! benchmark. The same [`Renderer`] and [`Views`] as the window.

use iep_geom::Axes;
use image::RgbaImage;

use crate::camera::OrbitCamera;
use crate::headless::headless_device;
use crate::render::{RenderError, Renderer};
use crate::role::PerRole;
use crate::scene::{ColourMap, Scene};
use crate::views::Views;

/// A headless device with the renderer and the views, for many frames.
pub struct Offscreen {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description (e.g. "llvmpipe").
    pub adapter: wgpu::AdapterInfo,
    /// The pipelines.
    pub renderer: Renderer,
    /// The three views.
    pub views: Views,
}

impl Offscreen {
    /// A headless device (software when there is no GPU) with views of `width` × `height`.
    pub fn new(width: u32, height: u32) -> Result<Offscreen, RenderError> {
        let (device, queue, adapter) = headless_device()?;
        let renderer = Renderer::new(&device);
        let views = Views::new(&device, &renderer, width, height);
        Ok(Offscreen {
            device,
            queue,
            adapter,
            renderer,
            views,
        })
    }

    /// Uploads the scene's meshes as drawn ([`Scene::drawn`], frames read by `axes`) with
    /// each view's colour map.
    pub fn set_scene(&mut self, scene: &Scene, maps: PerRole<ColourMap>, axes: Axes) {
        for (role, &map) in maps.iter() {
            let colouring = scene.colouring(map, role);
            let drawn = scene.drawn(role, axes);
            let mesh = drawn.as_deref().map(|m| (m, colouring.colours.as_slice()));
            self.views.set_mesh(&self.device, &self.queue, role, mesh);
        }
    }

    /// Draws the views and reads them back side by side.
    pub fn render(&self, camera: &OrbitCamera, wireframe: bool) -> Result<RgbaImage, RenderError> {
        self.views
            .draw(&self.renderer, &self.device, &self.queue, camera, wireframe);
        self.views.read(&self.device, &self.queue)
    }
}
