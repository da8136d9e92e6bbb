//! Rendering without a window: a headless device (the default adapter, else a software one),
//! reading a view's texture back into an image, and views laid side by side. `--screenshot`,
//! the tests and the benchmarks use them; the window never does.

use image::RgbaImage;

use crate::render::{BACKGROUND, RenderError, ViewTarget};

impl ViewTarget {
    /// Copies the colour texture back into an image (blocks until the GPU is done).
    pub fn read(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<RgbaImage, RenderError> {
        let (width, height) = self.size();
        let row = width * 4;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("iep readback"),
            size: u64::from(padded * height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            self.colour.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(height),
                },
            },
            self.colour.size(),
        );
        queue.submit([encoder.finish()]);
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| RenderError::Readback(e.to_string()))?
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let mut pixels = Vec::with_capacity((row * height) as usize);
        for r in 0..height as usize {
            pixels.extend_from_slice(&data[r * padded as usize..][..row as usize]);
        }
        drop(data);
        buffer.unmap();
        RgbaImage::from_raw(width, height, pixels)
            .ok_or_else(|| RenderError::Readback("image size mismatch".into()))
    }
}

/// A device for rendering without a window: the default adapter, else a software fallback.
pub fn headless_device() -> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo), RenderError> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let request = |force_fallback_adapter| {
        pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            force_fallback_adapter,
            ..Default::default()
        }))
    };
    let adapter = request(false)
        .or_else(|_| request(true))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
    let info = adapter.get_info();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("iep headless"),
        required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
        ..Default::default()
    }))
    .map_err(|e| RenderError::Device(e.to_string()))?;
    Ok((device, queue, info))
}

/// Images side by side, top-aligned, on the background colour.
///
/// ```
/// use image::RgbaImage;
/// let row = iep_viewer::headless::side_by_side(&[RgbaImage::new(2, 3), RgbaImage::new(4, 1)]);
/// assert_eq!(row.dimensions(), (6, 3));
/// ```
pub fn side_by_side(images: &[RgbaImage]) -> RgbaImage {
    let width = images.iter().map(image::ImageBuffer::width).sum();
    let height = images
        .iter()
        .map(image::ImageBuffer::height)
        .max()
        .unwrap_or(0);
    let [r, g, b] = BACKGROUND;
    let mut out = RgbaImage::from_pixel(width, height, image::Rgba([r, g, b, 255]));
    let mut x = 0;
    for image in images {
        image::imageops::replace(&mut out, image, i64::from(x), 0);
        x += image.width();
    }
    out
}
