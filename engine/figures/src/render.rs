//! Offscreen rendering of egui drawing code through wgpu into an RGBA image, and PNG files.
//!
//! No window and no display: wgpu picks an adapter without a surface. On a machine with no GPU that
//! is a software rasteriser: Mesa's lavapipe (Vulkan, package mesa-vulkan-drivers) or llvmpipe
//! (GL through EGL). `WGPU_BACKEND` (vulkan, gl) picks one, `WGPU_ADAPTER_NAME` an adapter by name.
//! egui_plot sizes its axes from the previous pass, so every frame is run twice before it is drawn.

use std::path::Path;

/// Why nothing could be rendered or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No wgpu adapter: no GPU and no software rasteriser reachable.
    #[error(
        "no graphics adapter ({reason}); figures need a GPU or Mesa's software rasterisers \
         (apt-get install mesa-vulkan-drivers libegl-mesa0), and WGPU_BACKEND=vulkan or gl to pick one"
    )]
    NoAdapter {
        /// Each backend tried with wgpu's reason for finding no adapter on it.
        reason: String,
    },
    /// The device would not open, or reading the rendered image back failed.
    #[error("the graphics device failed: {0}")]
    Device(
        /// wgpu's error (requesting the device, polling it, mapping the readback buffer), or the
        /// channel's if the mapping callback never answered.
        #[source]
        Box<dyn std::error::Error + Send + Sync>,
    ),
    /// The PNG file could not be created or written.
    #[error("{file}: {source}")]
    Write {
        /// The file's path.
        file: String,
        /// The error of the file system (`std::io::Error`) or of the PNG encoder
        /// (`png::EncodingError`).
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// An RGBA8 image, rows top to bottom, sRGB.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels, four bytes (R, G, B, A) each, `width` x `height` of them without padding.
    pub rgba: Vec<u8>,
}

impl Image {
    /// The pixel at (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = ((y * self.width + x) * 4) as usize;
        [
            self.rgba[i],
            self.rgba[i + 1],
            self.rgba[i + 2],
            self.rgba[i + 3],
        ]
    }

    /// Writes the image as a PNG file.
    pub fn save_png(&self, path: &Path) -> Result<(), RenderError> {
        let err = |source: Box<dyn std::error::Error + Send + Sync>| RenderError::Write {
            file: path.display().to_string(),
            source,
        };
        let file = std::fs::File::create(path).map_err(|e| err(e.into()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut w = enc.write_header().map_err(|e| err(e.into()))?;
        w.write_image_data(&self.rgba).map_err(|e| err(e.into()))?;
        w.finish().map_err(|e| err(e.into()))
    }
}

/// A wgpu device with egui's renderer, drawing into textures it reads back.
pub struct Offscreen {
    device: wgpu::Device,
    queue: wgpu::Queue,
    renderer: egui_wgpu::Renderer,
    /// The adapter used, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Gl)".
    pub adapter: String,
}

const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

impl Offscreen {
    /// Finds an adapter (no surface needed) and opens a device on it: the backends `WGPU_BACKEND`
    /// names, else Vulkan, then GL (asking GL first would have EGL probe for a Wayland display
    /// and complain on the console that there is none).
    pub fn new() -> Result<Offscreen, RenderError> {
        let tries = match wgpu::Backends::from_env() {
            Some(b) => vec![b],
            None => vec![wgpu::Backends::VULKAN, wgpu::Backends::GL],
        };
        let mut reasons = Vec::new();
        let mut found = None;
        for backends in tries {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            desc.backends = backends;
            let instance = wgpu::Instance::new(desc);
            match pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
                ..Default::default()
            })) {
                Ok(a) => {
                    found = Some(a);
                    break;
                }
                Err(e) => reasons.push(format!("{backends:?}: {e}")),
            }
        }
        let adapter = found.ok_or_else(|| RenderError::NoAdapter {
            reason: reasons.join("; "),
        })?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sim figures"),
            required_limits:
                wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.into()))?;
        let renderer = egui_wgpu::Renderer::new(
            &device,
            FORMAT,
            egui_wgpu::RendererOptions {
                // Antialiased by egui's feathering; no dithering, so images compare exactly.
                dithering: false,
                ..Default::default()
            },
        );
        Ok(Offscreen {
            device,
            queue,
            renderer,
            adapter: format!("{} ({:?})", info.name, info.backend),
        })
    }

    /// Runs `draw` (twice: egui_plot lays its axes out from the pass before) in a light theme on a
    /// `width` x `height` pixel canvas at `pixels_per_point`, and returns the second pass drawn.
    pub fn render(
        &mut self,
        width: u32,
        height: u32,
        pixels_per_point: f32,
        draw: impl FnMut(&mut egui::Ui),
    ) -> Result<Image, RenderError> {
        let (primitives, delta, ppp) = self.tessellate(width, height, pixels_per_point, draw);
        // Each texture's deltas in order (the whole atlas first, then patches).
        for (id, deltas) in &delta.set {
            for d in deltas {
                self.renderer
                    .update_texture(&self.device, &self.queue, *id, d);
            }
        }
        let texture = self.target(width, height);
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [width, height],
            pixels_per_point: ppp,
        };
        let (mut encoder, mut buffers) = self.encode_pass(&view, &primitives, &screen);
        let readback = Readback::new(&self.device, width, height);
        readback.copy_from(&mut encoder, &texture);
        buffers.push(encoder.finish());
        self.queue.submit(buffers);
        let rgba = readback.read(&self.device)?;
        for id in &delta.free {
            self.renderer.free_texture(id);
        }
        Ok(Image {
            width,
            height,
            rgba,
        })
    }

    /// Runs `draw` twice in a light theme on a `width` x `height` pixel canvas at
    /// `pixels_per_point`: the second pass's triangles, the texture changes of both passes and
    /// the pixels per point they were laid out at.
    fn tessellate(
        &self,
        width: u32,
        height: u32,
        pixels_per_point: f32,
        mut draw: impl FnMut(&mut egui::Ui),
    ) -> (Vec<egui::ClippedPrimitive>, egui::TexturesDelta, f32) {
        let ctx = egui::Context::default();
        ctx.set_visuals(egui::Visuals::light());
        ctx.set_pixels_per_point(pixels_per_point);
        let input = || egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(
                    width as f32 / pixels_per_point,
                    height as f32 / pixels_per_point,
                ),
            )),
            max_texture_side: Some(self.device.limits().max_texture_dimension_2d as usize),
            ..Default::default()
        };
        let frame = |ui: &mut egui::Ui| {
            egui::CentralPanel::default()
                .frame(egui::Frame::central_panel(ui.style()).fill(egui::Color32::WHITE))
                .show(ui, |ui| draw(ui));
        };
        let mut frame = frame;
        let mut out = ctx.run_ui(input(), &mut frame);
        out.append(ctx.run_ui(input(), &mut frame));
        let ppp = out.pixels_per_point;
        let primitives = ctx.tessellate(std::mem::take(&mut out.shapes), ppp);
        let delta = std::mem::take(&mut out.textures_delta);
        (primitives, delta, ppp)
    }

    /// The `width` x `height` texture a figure is drawn into and copied from.
    fn target(&self, width: u32, height: u32) -> wgpu::Texture {
        self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("figure"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    }

    /// A command encoder holding the render pass of `primitives` into `view` (cleared to white),
    /// and the command buffers egui's renderer filled its vertex and index buffers with.
    fn encode_pass(
        &mut self,
        view: &wgpu::TextureView,
        primitives: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
    ) -> (wgpu::CommandEncoder, Vec<wgpu::CommandBuffer>) {
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("figure"),
            });
        let buffers = self.renderer.update_buffers(
            &self.device,
            &self.queue,
            &mut encoder,
            primitives,
            screen,
        );
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("figure"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            self.renderer.render(&mut pass, primitives, screen);
        }
        (encoder, buffers)
    }
}

/// A buffer the device copies a `width` x `height` texture into and the CPU reads back, its rows
/// `padded` bytes apart (wgpu's alignment) where `row` bytes are the pixels'.
struct Readback {
    buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    row: u32,
    padded: u32,
}

impl Readback {
    /// A readback buffer on `device` for a `width` x `height` RGBA8 texture.
    fn new(device: &wgpu::Device, width: u32, height: u32) -> Readback {
        // Rows of the copy are padded to wgpu's alignment.
        let row = width * 4;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("figure readback"),
            size: u64::from(padded) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Readback {
            buffer,
            width,
            height,
            row,
            padded,
        }
    }

    /// Records in `encoder` the copy of all of `texture` into the buffer.
    fn copy_from(&self, encoder: &mut wgpu::CommandEncoder, texture: &wgpu::Texture) {
        let (width, height, padded) = (self.width, self.height, self.padded);
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
    }

    /// The copied pixels, top row first without the padding, once `device` has finished the
    /// submitted copy; the buffer is unmapped again.
    fn read(&self, device: &wgpu::Device) -> Result<Vec<u8>, RenderError> {
        let (height, row, padded) = (self.height, self.row, self.padded);
        let slice = self.buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            // The receiver waits below; if it is gone, no one needs the result.
            tx.send(r).ok();
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Device(e.into()))?;
        rx.recv()
            .map_err(|e| RenderError::Device(e.into()))?
            .map_err(|e| RenderError::Device(e.into()))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Device(e.into()))?;
        let mut rgba = Vec::with_capacity((row * height) as usize);
        for r in 0..height as usize {
            let start = r * padded as usize;
            rgba.extend_from_slice(&data[start..start + row as usize]);
        }
        drop(data);
        self.buffer.unmap();
        Ok(rgba)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    /// A PNG written into a directory that does not exist fails with the file system's
    /// `io::Error` as its source, and the message is still "path: io error".
    #[test]
    fn a_write_error_keeps_the_io_error_as_its_source() {
        let image = Image {
            width: 1,
            height: 1,
            rgba: vec![255, 0, 0, 255],
        };
        let dir =
            std::env::temp_dir().join(format!("sim-figures-no-such-dir-{}", std::process::id()));
        assert!(!dir.exists(), "{} should not exist", dir.display());
        let path = dir.join("figure.png");
        let Err(err) = image.save_png(&path) else {
            panic!("writing into the missing {} succeeded", dir.display());
        };
        assert!(matches!(err, RenderError::Write { .. }), "{err:?}");
        let Some(io) = err
            .source()
            .and_then(|s| s.downcast_ref::<std::io::Error>())
        else {
            panic!("the source of {err:?} is not an io::Error");
        };
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
        assert_eq!(err.to_string(), format!("{}: {io}", path.display()));
    }
}
