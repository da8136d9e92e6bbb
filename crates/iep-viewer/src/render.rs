//! The one renderer of the viewer: each view is drawn by our own wgpu pass into its own colour
//! and depth texture. The window shows those textures as egui images; `--screenshot` and the
//! tests read them back. No second code path.

use glam::Vec3;
use iep_geom::Mesh;
use wgpu::util::DeviceExt;

use crate::camera::OrbitCamera;

/// The views' colour format: shading is computed in linear light and stored sRGB-encoded.
pub const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The views' background, sRGB.
pub const BACKGROUND: [u8; 3] = [30, 32, 38];
const WIRE: [f32; 3] = [0.05, 0.05, 0.06];

/// What can go wrong on the GPU side.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No wgpu adapter, not even a software one.
    #[error("no graphics adapter found (not even a software one): {0}")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the graphics adapter gave no device: {0}")]
    Device(String),
    /// Reading a rendered texture back failed.
    #[error("reading the rendered image back failed: {0}")]
    Readback(String),
}

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    colour: [f32; 3],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Uniforms {
    view_projection: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
    wire: [f32; 4],
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A mesh on the GPU: vertices (position, normal, colour), triangles and edges.
pub struct GpuMesh {
    vertices: wgpu::Buffer,
    triangles: wgpu::Buffer,
    triangle_indices: u32,
    edges: wgpu::Buffer,
    edge_indices: u32,
}

impl GpuMesh {
    /// Uploads `mesh` with per-vertex sRGB `colours` (one per vertex).
    pub fn new(device: &wgpu::Device, mesh: &Mesh, colours: &[[f32; 3]]) -> Self {
        let triangles: Vec<u32> = mesh.faces().iter().flatten().copied().collect();
        let edges: Vec<u32> = mesh.topology().edges().iter().flatten().copied().collect();
        let index = |contents: &[u32], label| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(contents),
                usage: wgpu::BufferUsages::INDEX,
            })
        };
        GpuMesh {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("iep vertices"),
                contents: bytemuck::cast_slice(&Self::vertex_data(mesh, colours)),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            }),
            triangles: index(&triangles, "iep triangles"),
            triangle_indices: triangles.len() as u32,
            edges: index(&edges, "iep edges"),
            edge_indices: edges.len() as u32,
        }
    }

    fn vertex_data(mesh: &Mesh, colours: &[[f32; 3]]) -> Vec<Vertex> {
        let normals = mesh.vertex_normals();
        mesh.positions()
            .iter()
            .zip(&normals)
            .enumerate()
            .map(|(i, (p, n))| Vertex {
                position: p.to_array(),
                normal: n.to_array(),
                colour: colours
                    .get(i)
                    .copied()
                    .unwrap_or(crate::colormap::PLAIN)
                    .map(srgb_to_linear),
            })
            .collect()
    }

    /// Replaces positions and colours in place (same vertex count as at creation).
    pub fn update(&self, queue: &wgpu::Queue, mesh: &Mesh, colours: &[[f32; 3]]) {
        let data = Self::vertex_data(mesh, colours);
        queue.write_buffer(&self.vertices, 0, bytemuck::cast_slice(&data));
    }
}

/// One view's colour and depth textures.
pub struct ViewTarget {
    pub(crate) colour: wgpu::Texture,
    colour_view: wgpu::TextureView,
    display_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
}

/// One view's uniform buffer and its bind group, made once per view and rewritten each frame.
pub struct ViewUniforms {
    buffer: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl ViewTarget {
    /// Textures of `width` × `height` pixels (at least 1 × 1).
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Self {
        let size = wgpu::Extent3d {
            width: width.max(1),
            height: height.max(1),
            depth_or_array_layers: 1,
        };
        let texture = |format, usage, view_formats: &[wgpu::TextureFormat], label| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats,
            })
        };
        let colour = texture(
            COLOUR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            &[DISPLAY_FORMAT],
            "iep view colour",
        );
        let depth = texture(
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            &[],
            "iep view depth",
        );
        ViewTarget {
            display_view: colour.create_view(&wgpu::TextureViewDescriptor {
                format: Some(DISPLAY_FORMAT),
                ..Default::default()
            }),
            colour_view: colour.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            colour,
        }
    }

    /// The colour texture seen as plain `Rgba8Unorm`, what egui shows: egui blends in gamma
    /// space and expects gamma-encoded texels, which the sRGB target holds.
    pub fn display_view(&self) -> &wgpu::TextureView {
        &self.display_view
    }

    /// Width and height in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.colour.width(), self.colour.height())
    }
}

/// The pipelines (filled, wireframe) and their layout; created once per device.
pub struct Renderer {
    fill: wgpu::RenderPipeline,
    wire: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl Renderer {
    /// Compiles the shader and builds the pipelines.
    pub fn new(device: &wgpu::Device) -> Self {
        let shader = device.create_shader_module(wgpu::include_wgsl!("shader.wgsl"));
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("iep uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("iep pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3];
        let pipeline = |topology, fragment, bias| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("iep mesh"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attributes,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias,
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fragment),
                    compilation_options: Default::default(),
                    targets: &[Some(COLOUR_FORMAT.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        // The filled surface is pushed back a little so that its own edges draw over it.
        let pushed_back = wgpu::DepthBiasState {
            constant: 2,
            slope_scale: 1.0,
            clamp: 0.0,
        };
        Renderer {
            fill: pipeline(
                wgpu::PrimitiveTopology::TriangleList,
                "fs_fill",
                pushed_back,
            ),
            wire: pipeline(
                wgpu::PrimitiveTopology::LineList,
                "fs_wire",
                Default::default(),
            ),
            layout,
        }
    }

    /// A view's uniforms, bound to this renderer's layout.
    pub fn view_uniforms(&self, device: &wgpu::Device) -> ViewUniforms {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("iep view uniforms"),
            size: size_of::<Uniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("iep view uniforms"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            }],
        });
        ViewUniforms { buffer, bind_group }
    }

    /// Records one view: writes its `uniforms` for `camera`, clears `target`, then draws `mesh`
    /// (if any). Nothing is allocated.
    #[allow(clippy::too_many_arguments)] // one view's whole state, each part owned elsewhere
    pub fn draw(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &ViewTarget,
        uniforms: &ViewUniforms,
        mesh: Option<&GpuMesh>,
        camera: &OrbitCamera,
        wireframe: bool,
    ) {
        let (width, height) = target.size();
        let eye = camera.eye();
        let forward = (camera.target - eye).normalize();
        let right = forward.cross(camera.up()).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let light = -forward + 0.6 * up - 0.4 * right; // a headlight from the upper left
        let values = Uniforms {
            view_projection: camera
                .view_projection(width as f32 / height as f32)
                .to_cols_array_2d(),
            eye: eye.extend(1.0).to_array(),
            light: light.extend(0.0).to_array(),
            wire: [WIRE[0], WIRE[1], WIRE[2], 1.0],
        };
        queue.write_buffer(&uniforms.buffer, 0, bytemuck::bytes_of(&values));
        let [r, g, b] = BACKGROUND.map(|c| srgb_to_linear(f32::from(c) / 255.0) as f64);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("iep view"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.colour_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let Some(mesh) = mesh else { return };
        pass.set_bind_group(0, &uniforms.bind_group, &[]);
        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
        pass.set_pipeline(&self.fill);
        pass.set_index_buffer(mesh.triangles.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.triangle_indices, 0, 0..1);
        if wireframe {
            pass.set_pipeline(&self.wire);
            pass.set_index_buffer(mesh.edges.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.edge_indices, 0, 0..1);
        }
    }
}
