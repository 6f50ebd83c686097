//! The wgpu renderer behind the 3D view. Two pipelines: the mesh (one vertex buffer, per face corner, the
//! checker texture with mips) and its seams on top (one instance per segment, a screen-space quad each);
//! 4× MSAA where the target format allows it. WebGPU when the browser has an adapter, else WebGL2 through
//! wgpu's GLES backend; the same WGSL shader on both.

use crate::scene::{checker_mips, BACKGROUND, CHECKER_SIZE, SEAM_BYTES, VERTEX_BYTES};
use wgpu::util::DeviceExt;

const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;
/// Bytes of the uniforms: the matrix and three vec4 (shader.wgsl's `Uniforms`).
const UNIFORM_BYTES: usize = 112;
/// Half a seam line's width, in pixels.
const SEAM_HALF_WIDTH: f32 = 1.25;
/// How far the seams move towards the eye, as a fraction of their distance to it.
const SEAM_BIAS: f32 = 0.004;

/// What one frame shows besides the geometry.
pub struct Frame {
    /// Projection × view, column-major.
    pub mvp: [f32; 16],
    /// The camera's position.
    pub eye: [f32; 3],
    /// Draw the checker (the mesh has UVs).
    pub textured: bool,
    /// Tint the highlighted faces and dim the rest.
    pub highlight: bool,
    /// Draw the seam segments.
    pub seams: bool,
}

pub struct Gpu {
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    pipeline: wgpu::RenderPipeline,
    seam_pipeline: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    samples: u32,
    /// Depth (and, with MSAA, colour) targets for the current size.
    targets: Option<(wgpu::TextureView, Option<wgpu::TextureView>)>,
    vertices: Option<(wgpu::Buffer, u32)>,
    /// Seam segments (instances) and their number.
    seams: Option<(wgpu::Buffer, u32)>,
    backend: &'static str,
    srgb: bool,
    /// The last error the device reported (validation, out of memory); shown instead of panicking.
    errors: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

impl Gpu {
    /// Set up on `canvas`: WebGPU if an adapter answers, else WebGL2.
    pub async fn new(canvas: web_sys::HtmlCanvasElement) -> Result<Gpu, String> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::BROWSER_WEBGPU | wgpu::Backends::GL;
        let instance = wgpu::util::new_instance_with_webgpu_detection(desc).await;
        let (w, h) = (canvas.width().max(1), canvas.height().max(1));
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
            .map_err(|e| {
                format!("this browser has neither WebGPU nor WebGL2 for the 3D view ({e})")
            })?;
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::LowPower,
                force_fallback_adapter: false,
                compatible_surface: Some(&surface),
                ..Default::default()
            })
            .await
            .map_err(|e| format!("no graphics adapter for the 3D view ({e})"))?;
        let backend = match adapter.get_info().backend {
            wgpu::Backend::BrowserWebGpu => "WebGPU",
            wgpu::Backend::Gl => "WebGL2",
            _ => "other",
        };
        let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
        let limits = wgpu::Limits {
            max_buffer_size: adapter.limits().max_buffer_size,
            ..limits
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("dreamuv view"),
                required_features: wgpu::Features::empty(),
                required_limits: limits,
                ..Default::default()
            })
            .await
            .map_err(|e| format!("the {backend} device for the 3D view failed: {e}"))?;
        let errors = std::sync::Arc::new(std::sync::Mutex::new(None));
        {
            let errors = errors.clone();
            device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
                web_sys::console::error_1(&format!("3D view: {e}").into());
                if let Ok(mut slot) = errors.lock() {
                    *slot = Some(e.to_string());
                }
            }));
        }

        let caps = surface.get_capabilities(&adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| format!("the {backend} canvas offers no texture format"))?;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: w,
            height: h,
            present_mode: wgpu::PresentMode::Fifo,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            ..surface
                .get_default_config(&adapter, w, h)
                .ok_or_else(|| format!("the {backend} canvas cannot be configured"))?
        };
        surface.configure(&device, &config);
        let samples = if adapter
            .get_texture_format_features(format)
            .flags
            .sample_count_supported(4)
        {
            4
        } else {
            1
        };

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("view shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view bindings"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("view uniforms"),
            size: UNIFORM_BYTES as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mips = checker_mips(CHECKER_SIZE);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("checker"),
            size: wgpu::Extent3d {
                width: CHECKER_SIZE,
                height: CHECKER_SIZE,
                depth_or_array_layers: 1,
            },
            mip_level_count: mips.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (level, (size, pixels)) in mips.iter().enumerate() {
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: level as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                pixels,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(size * 4),
                    rows_per_image: Some(*size),
                },
                wgpu::Extent3d {
                    width: *size,
                    height: *size,
                    depth_or_array_layers: 1,
                },
            );
        }
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("checker sampler"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("view bind group"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(
                        &texture.create_view(&Default::default()),
                    ),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("view pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("view pipeline"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: VERTEX_BYTES as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x2],
                })],
            },
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let seam_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("seam pipeline"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_seam"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: SEAM_BYTES as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
                })],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: samples,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_seam"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        Ok(Gpu {
            surface,
            device,
            queue,
            srgb: format.is_srgb(),
            config,
            pipeline,
            seam_pipeline,
            uniforms,
            bind_group,
            samples,
            targets: None,
            vertices: None,
            seams: None,
            backend,
            errors,
        })
    }

    /// "WebGPU" or "WebGL2".
    pub fn backend(&self) -> &'static str {
        self.backend
    }

    /// The last error the device reported since the previous call, if any.
    pub fn take_error(&self) -> Option<String> {
        self.errors.lock().ok().and_then(|mut e| e.take())
    }

    /// Replace the vertex data (bytes as `scene::ViewMesh::vertices` makes them); empty: draw nothing.
    pub fn set_vertices(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut slot = self.vertices.take();
        let out = self.fill(
            &mut slot,
            bytes,
            VERTEX_BYTES,
            "vertex data",
            "view vertices",
        );
        self.vertices = slot;
        out
    }

    /// Replace the seam segments (bytes as `scene::ViewMesh::seams` makes them); empty: none.
    pub fn set_seams(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut slot = self.seams.take();
        let out = self.fill(&mut slot, bytes, SEAM_BYTES, "seam data", "view seams");
        self.seams = slot;
        out
    }

    /// Put `bytes` (items of `stride` bytes) into the vertex buffer in `slot`, reusing it when the count is
    /// the same; empty: no buffer. Too many bytes for the device: an error, and no buffer.
    fn fill(
        &self,
        slot: &mut Option<(wgpu::Buffer, u32)>,
        bytes: &[u8],
        stride: usize,
        what: &str,
        label: &str,
    ) -> Result<(), String> {
        if bytes.is_empty() {
            *slot = None;
            return Ok(());
        }
        let max = self.device.limits().max_buffer_size;
        if bytes.len() as u64 > max {
            *slot = None;
            return Err(format!(
                "the mesh needs {} MiB of {what}, more than the {} device allows ({} MiB): the 3D view is off for it",
                bytes.len() >> 20,
                self.backend,
                max >> 20
            ));
        }
        let count = (bytes.len() / stride) as u32;
        match slot {
            Some((buffer, n)) if *n == count => self.queue.write_buffer(buffer, 0, bytes),
            _ => {
                let buffer = self
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(label),
                        contents: bytes,
                        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    });
                *slot = Some((buffer, count));
            }
        }
        Ok(())
    }

    /// Draw one frame of `width` × `height` pixels.
    pub fn draw(&mut self, width: u32, height: u32, frame: &Frame) -> Result<(), String> {
        let (width, height) = (width.clamp(1, 8192), height.clamp(1, 8192));
        if self.config.width != width || self.config.height != height || self.targets.is_none() {
            self.config.width = width;
            self.config.height = height;
            self.surface.configure(&self.device, &self.config);
            self.targets = None;
        }
        let flags = [
            frame.textured as u8 as f32,
            frame.highlight as u8 as f32,
            self.srgb as u8 as f32,
            0.0,
        ];
        let [ex, ey, ez] = frame.eye;
        let eye = [ex, ey, ez, SEAM_BIAS];
        let viewport = [width as f32, height as f32, SEAM_HALF_WIDTH, 0.0];
        let mut u = Vec::with_capacity(UNIFORM_BYTES);
        for x in frame.mvp.iter().chain(&flags).chain(&eye).chain(&viewport) {
            u.extend_from_slice(&x.to_le_bytes());
        }
        self.queue.write_buffer(&self.uniforms, 0, &u);
        let surface_texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(())
            }
            other => {
                // reconfigure and try once more
                self.surface.configure(&self.device, &self.config);
                match self.surface.get_current_texture() {
                    wgpu::CurrentSurfaceTexture::Success(t)
                    | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
                    _ => {
                        return Err(format!(
                            "the {} canvas has no frame to draw into ({other:?})",
                            self.backend
                        ))
                    }
                }
            }
        };
        let view = surface_texture.texture.create_view(&Default::default());
        let (depth, msaa) = &*self
            .targets
            .get_or_insert_with(|| make_targets(&self.device, &self.config, self.samples));
        let bg = BACKGROUND.map(|c| if self.srgb { c.powf(2.2) } else { c });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("view frame"),
            });
        {
            let (target, resolve) = match msaa {
                Some(m) => (m, Some(&view)),
                None => (&view, None),
            };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("view pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: resolve,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg[0],
                            g: bg[1],
                            b: bg[2],
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth,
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
            if let Some((buffer, count)) = &self.vertices {
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &self.bind_group, &[]);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..*count, 0..1);
                if let (true, Some((seams, n))) = (frame.seams, &self.seams) {
                    pass.set_pipeline(&self.seam_pipeline);
                    pass.set_vertex_buffer(0, seams.slice(..));
                    pass.draw(0..6, 0..*n);
                }
            }
        }
        self.queue.submit([encoder.finish()]);
        self.queue.present(surface_texture);
        match self.take_error() {
            Some(e) => Err(format!("the {} device reported: {e}", self.backend)),
            None => Ok(()),
        }
    }
}

/// The depth target (and, with MSAA, the colour target) for `config`'s size.
fn make_targets(
    device: &wgpu::Device,
    config: &wgpu::SurfaceConfiguration,
    samples: u32,
) -> (wgpu::TextureView, Option<wgpu::TextureView>) {
    let size = wgpu::Extent3d {
        width: config.width,
        height: config.height,
        depth_or_array_layers: 1,
    };
    let make = |format, label| {
        device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default())
    };
    let depth = make(DEPTH, "view depth");
    let msaa = (samples > 1).then(|| make(config.format, "view colour"));
    (depth, msaa)
}
