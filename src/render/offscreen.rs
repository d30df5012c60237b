//! Headless rendering: a device without a window, an offscreen target, and readback into an
//! image (the CLI screenshot and the golden-image tests).

use std::sync::mpsc;

use image::RgbaImage;

use super::camera::Camera;
use super::renderer::{Renderer, ViewportTarget};
use super::scene::SceneView;
use super::RenderError;

/// Which kind of adapter [`HeadlessGpu::new`] prefers when several are available.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AdapterPreference {
    /// A real GPU (discrete, then integrated, then virtual), else a software one.
    #[default]
    Hardware,
    /// A software rasterizer (llvmpipe, lavapipe, WARP) first: the same pixels everywhere,
    /// which is what golden-image tests want.
    Software,
}

/// A device and queue without a window.
pub struct HeadlessGpu {
    /// The adapter the device came from.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter is (name, backend, device type).
    pub info: wgpu::AdapterInfo,
}

fn type_rank(t: wgpu::DeviceType, pref: AdapterPreference) -> u8 {
    use wgpu::DeviceType as D;
    match (pref, t) {
        (AdapterPreference::Hardware, D::DiscreteGpu) => 0,
        (AdapterPreference::Hardware, D::IntegratedGpu) => 1,
        (AdapterPreference::Hardware, D::VirtualGpu) => 2,
        (AdapterPreference::Hardware, D::Other) => 3,
        (AdapterPreference::Hardware, D::Cpu) => 4,
        (AdapterPreference::Software, D::Cpu) => 0,
        (AdapterPreference::Software, D::Other) => 1,
        (AdapterPreference::Software, D::VirtualGpu) => 2,
        (AdapterPreference::Software, D::IntegratedGpu) => 3,
        (AdapterPreference::Software, D::DiscreteGpu) => 4,
    }
}

fn backend_rank(b: wgpu::Backend) -> u8 {
    match b {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        wgpu::Backend::Gl => 1,
        _ => 2,
    }
}

/// `vulkan, gl`, for messages.
fn backend_names(backends: wgpu::Backends) -> String {
    let names: Vec<String> = backends
        .iter_names()
        .map(|(name, _)| name.to_lowercase())
        .collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

/// `name (backend, device type)`, for messages.
#[must_use]
pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
}

/// The best adapter of `backends` that can render into and copy from our colour format.
fn best_adapter(backends: wgpu::Backends, pref: AdapterPreference) -> Option<wgpu::Adapter> {
    let desc = wgpu::InstanceDescriptor {
        backends,
        ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
    };
    let instance = wgpu::Instance::new(desc);
    let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
    adapters.retain(|a| {
        let f = a.get_texture_format_features(ViewportTarget::COLOUR_FORMAT);
        f.allowed_usages
            .contains(wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC)
    });
    adapters.sort_by_key(|a| {
        let i = a.get_info();
        (type_rank(i.device_type, pref), backend_rank(i.backend))
    });
    adapters.into_iter().next().or_else(|| {
        // Some platforms list no adapters but still hand out a fallback one.
        pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::None,
            force_fallback_adapter: true,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .ok()
    })
}

impl HeadlessGpu {
    /// Opens a device on the best adapter of the backends named by `WGPU_BACKEND` (all when
    /// unset), ranked by `pref`; Vulkan/Metal/DX12 before GL among equals. The error for "no
    /// adapter" names the packages that provide a software one.
    pub fn new(pref: AdapterPreference) -> Result<Self, RenderError> {
        // With WGPU_BACKEND unset, try Vulkan/Metal/DX12 before starting GL at all (GL's EGL
        // probing is slow and chatty when there is no GPU).
        let from_env = wgpu::Backends::from_env();
        let rounds: &[wgpu::Backends] = match &from_env {
            Some(b) => std::slice::from_ref(b),
            None => &[wgpu::Backends::PRIMARY, wgpu::Backends::SECONDARY],
        };
        let adapter = rounds
            .iter()
            .find_map(|&backends| best_adapter(backends, pref))
            .ok_or_else(|| RenderError::NoAdapter {
                backends: backend_names(from_env.unwrap_or(wgpu::Backends::all())),
            })?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ik headless device"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|source| RenderError::RequestDevice {
            adapter: describe_adapter(&info),
            source,
        })?;
        Ok(Self {
            adapter,
            device,
            queue,
            info,
        })
    }
}

/// Runs `f` with validation and out-of-memory errors captured instead of panicking.
pub(crate) fn scoped<T>(device: &wgpu::Device, f: impl FnOnce() -> T) -> Result<T, RenderError> {
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let out = f();
    let v = pollster::block_on(validation.pop());
    let o = pollster::block_on(oom.pop());
    match v.or(o) {
        Some(e) => Err(RenderError::Gpu(format!("{e}").replace('\n', " "))),
        None => Ok(out),
    }
}

/// Copies a single-sample `Rgba8Unorm`, `Rgba8UnormSrgb`, `Bgra8Unorm` or `Bgra8UnormSrgb`
/// texture (with `COPY_SRC` usage) into an image, removing the row padding wgpu needs.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<RgbaImage, RenderError> {
    use wgpu::TextureFormat as F;
    let bgra = match texture.format() {
        F::Rgba8Unorm | F::Rgba8UnormSrgb => false,
        F::Bgra8Unorm | F::Bgra8UnormSrgb => true,
        other => {
            return Err(RenderError::Readback(format!(
                "cannot read back a {other:?} texture"
            )))
        }
    };
    let (width, height) = (texture.width(), texture.height());
    let unpadded = width * 4;
    let padded =
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("ik readback"),
        size: u64::from(padded) * u64::from(height),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("ik readback"),
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        texture.size(),
    );
    queue.submit([encoder.finish()]);
    let slice = buffer.slice(..);
    let (tx, rx) = mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        // The receiver waits below; if it is gone there is nobody to tell.
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    rx.recv()
        .map_err(|e| RenderError::Readback(e.to_string()))?
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let mut pixels = Vec::with_capacity((unpadded * height) as usize);
    {
        let view = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        for row in view.chunks(padded as usize) {
            pixels.extend_from_slice(&row[..unpadded as usize]);
        }
    }
    buffer.unmap();
    if bgra {
        for px in pixels.chunks_exact_mut(4) {
            px.swap(0, 2);
        }
    }
    RgbaImage::from_raw(width, height, pixels)
        .ok_or_else(|| RenderError::Readback("short image buffer".into()))
}

/// A headless device with a renderer and a reusable target: render many images cheaply.
pub struct OffscreenRenderer {
    gpu: HeadlessGpu,
    renderer: Renderer,
    target: Option<ViewportTarget>,
}

impl OffscreenRenderer {
    /// Opens a device (see [`HeadlessGpu::new`]) and builds the pipelines (no MSAA).
    pub fn new(pref: AdapterPreference) -> Result<Self, RenderError> {
        Self::with_skin_path(pref, super::SkinPath::Gpu)
    }

    /// [`OffscreenRenderer::new`] skinning meshes on `path` (`Gpu` where the adapter can).
    pub fn with_skin_path(
        pref: AdapterPreference,
        path: super::SkinPath,
    ) -> Result<Self, RenderError> {
        let gpu = HeadlessGpu::new(pref)?;
        let renderer = scoped(&gpu.device, || {
            Renderer::for_adapter_on(
                &gpu.adapter,
                &gpu.device,
                &gpu.queue,
                ViewportTarget::COLOUR_FORMAT,
                1,
                path,
            )
        })?;
        Ok(Self {
            gpu,
            renderer,
            target: None,
        })
    }

    /// The device in use.
    #[must_use]
    pub fn gpu(&self) -> &HeadlessGpu {
        &self.gpu
    }

    /// What the adapter is.
    #[must_use]
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.gpu.info
    }

    /// Whether meshes are skinned in the vertex shader (else on the CPU).
    #[must_use]
    pub fn gpu_skinning(&self) -> bool {
        self.renderer.gpu_skinning()
    }

    /// Uploads `model` for the following renders (`None`: draw no mesh).
    pub fn set_model(&mut self, model: Option<&super::MeshModel>) -> Result<(), RenderError> {
        let HeadlessGpu { device, queue, .. } = &self.gpu;
        let renderer = &mut self.renderer;
        scoped(device, || renderer.set_model(device, queue, model))?.map_err(RenderError::Gpu)
    }

    /// Renders `scene` through `camera` into a `width` × `height` image (sRGB, opaque).
    pub fn render(
        &mut self,
        scene: &SceneView,
        camera: &Camera,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, RenderError> {
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::BadSize { width, height, max });
        }
        let HeadlessGpu { device, queue, .. } = &self.gpu;
        let size = [width, height];
        let target = match &mut self.target {
            Some(t) => {
                t.resize(device, size);
                t
            }
            None => self.target.insert(ViewportTarget::new(device, size, 1)),
        };
        let renderer = &mut self.renderer;
        scoped(device, || {
            renderer.prepare(device, queue, scene, camera, size);
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("ik offscreen"),
            });
            renderer.render_to_target(&mut encoder, target);
            queue.submit([encoder.finish()]);
        })?;
        read_texture(device, queue, target.texture())
    }
}

/// Renders `scene` through `camera` into a `width` × `height` image on a fresh headless
/// device (preferring a hardware adapter). For many images, keep an [`OffscreenRenderer`].
pub fn render_offscreen(
    scene: &SceneView,
    camera: &Camera,
    width: u32,
    height: u32,
) -> Result<RgbaImage, RenderError> {
    OffscreenRenderer::new(AdapterPreference::Hardware)?.render(scene, camera, width, height)
}
