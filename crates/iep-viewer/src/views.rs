//! The three views on the GPU: one target and one mesh per view, drawn and read back the same
//! way in the window, in `--screenshot` and in the tests.

use iep_geom::Mesh;
use image::RgbaImage;

use crate::camera::OrbitCamera;
use crate::headless::side_by_side;
use crate::render::{GpuMesh, RenderError, Renderer, ViewTarget, ViewUniforms};
use crate::role::{PerRole, Role};

/// Targets, uniforms and meshes of the three views, all of one size.
pub struct Views {
    targets: PerRole<ViewTarget>,
    uniforms: PerRole<ViewUniforms>,
    /// Each view's buffers and the mesh they were made for (whose faces they hold).
    meshes: PerRole<Option<(GpuMesh, Mesh)>>,
    size: (u32, u32),
}

impl Views {
    /// Empty views of `width` × `height` pixels each, drawn by `renderer`.
    pub fn new(device: &wgpu::Device, renderer: &Renderer, width: u32, height: u32) -> Self {
        Views {
            targets: PerRole::from_fn(|_| ViewTarget::new(device, width, height)),
            uniforms: PerRole::from_fn(|_| renderer.view_uniforms(device)),
            meshes: PerRole::default(),
            size: (width.max(1), height.max(1)),
        }
    }

    /// Each view's size in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// New targets of another size (meshes are kept). Returns whether the size changed.
    pub fn resize(&mut self, device: &wgpu::Device, width: u32, height: u32) -> bool {
        let size = (width.max(1), height.max(1));
        if size == self.size {
            return false;
        }
        self.targets = PerRole::from_fn(|_| ViewTarget::new(device, size.0, size.1));
        self.size = size;
        true
    }

    /// A view's target (the window shows its colour texture).
    pub fn target(&self, role: Role) -> &ViewTarget {
        &self.targets[role]
    }

    /// Shows `mesh` with `colours` in a view (`None` empties it). Buffers are reused, and only
    /// the vertices rewritten, when the mesh has the faces of the one shown (a slider step);
    /// other faces (another body model of the same vertex count) get new buffers.
    pub fn set_mesh(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        role: Role,
        mesh: Option<(&Mesh, &[[f32; 3]])>,
    ) {
        let entry = &mut self.meshes[role];
        match (mesh, entry.as_ref()) {
            (None, _) => *entry = None,
            (Some((m, colours)), Some((gpu, shown))) if shown.same_topology(m).is_ok() => {
                gpu.update(queue, m, colours);
            }
            (Some((m, colours)), _) => {
                *entry = Some((GpuMesh::new(device, m, colours), m.clone()));
            }
        }
    }

    /// Draws the three views and submits the work.
    pub fn draw(
        &self,
        renderer: &Renderer,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        camera: &OrbitCamera,
        wireframe: bool,
    ) {
        let mut encoder = device.create_command_encoder(&Default::default());
        for (role, target) in self.targets.iter() {
            let mesh = self.meshes[role].as_ref().map(|(m, _)| m);
            let uniforms = &self.uniforms[role];
            renderer.draw(
                queue,
                &mut encoder,
                target,
                uniforms,
                mesh,
                camera,
                wireframe,
            );
        }
        queue.submit([encoder.finish()]);
    }

    /// The three views side by side, read back from the GPU.
    pub fn read(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<RgbaImage, RenderError> {
        let images = self
            .targets
            .iter()
            .map(|(_, t)| t.read(device, queue))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(side_by_side(&images))
    }
}
