//! Pixels back from the GPU: a texture copied into a mapped buffer, waited for, and its padded
//! rows packed tightly. Knows nothing of what was drawn.

use super::RenderError;

/// Copies `texture` into `buffer` (rows of `padded_row_bytes`) after the work in `encoder`,
/// waits, and returns the pixels as tightly packed rows.
pub(super) fn read_back(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    mut encoder: wgpu::CommandEncoder,
    texture: &wgpu::Texture,
    buffer: &wgpu::Buffer,
    padded_row_bytes: u32,
    (width, height): (u32, u32),
) -> Result<Vec<u8>, RenderError> {
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row_bytes),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    let index = queue.submit([encoder.finish()]);
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: None,
        })
        .map_err(|e| RenderError::Device(format!("waiting for the frame: {e}")))?;
    rx.recv()
        .map_err(|e| RenderError::Device(format!("reading the frame back: {e}")))?
        .map_err(|e| RenderError::Device(format!("reading the frame back: {e}")))?;
    let mut rgba = Vec::with_capacity((width * height * 4) as usize);
    {
        let view = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Device(format!("reading the frame back: {e}")))?;
        for row in view.chunks(padded_row_bytes as usize) {
            rgba.extend_from_slice(&row[..(width * 4) as usize]);
        }
    }
    buffer.unmap();
    Ok(rgba)
}
