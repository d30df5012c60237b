//! The long-lived renderer (pipelines and GPU buffers) and the viewport's render target.

use std::ops::Range;

use bytemuck::{Pod, Zeroable};
use glam::{Vec2, Vec3};
use wgpu::util::DeviceExt;

use super::camera::Camera;
use super::mesh::{build_meshes, MeshKind};
use super::model::MeshModel;
use super::pipelines::{scene_pipelines, skin_pipeline, Target};
use super::scene::{palette, MeshInstance, SceneView, Srgba, ViewMode};
use super::skin_gpu::{GpuModel, SkinPath, SkinResources};

/// Depth format of every pass the renderer draws in.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Per-frame uniforms. Keep in sync with `struct Frame` in `shaders/*.wgsl` (the shader test
/// checks that the sizes agree).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct FrameUniforms {
    /// `clip_from_world` (column-major).
    pub clip_from_world: [[f32; 4]; 4],
    /// Eye position (xyz).
    pub eye: [f32; 4],
    /// Unit direction towards the key light (xyz, world).
    pub light_dir: [f32; 4],
    /// World up (xyz).
    pub up: [f32; 4],
    /// Viewport width, height, 1/width, 1/height (pixels).
    pub viewport: [f32; 4],
    /// Grid centre (xyz) and fade radius (w).
    pub grid: [f32; 4],
    /// Background gradient top colour (linear RGB).
    pub background_top: [f32; 4],
    /// Background gradient bottom colour (linear RGB).
    pub background_bottom: [f32; 4],
    /// x: 1 when the shader must encode sRGB itself (non-sRGB target).
    pub params: [u32; 4],
}

fn linear(c: Srgba) -> [f32; 4] {
    let f = |v: u8| {
        let s = f32::from(v) / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    [f(c[0]), f(c[1]), f(c[2]), f32::from(c[3]) / 255.0]
}

impl FrameUniforms {
    /// The uniforms for `scene` seen by `camera` in a viewport of `size` pixels.
    #[must_use]
    pub fn new(scene: &SceneView, camera: &Camera, size: [u32; 2], encode_srgb: bool) -> Self {
        let viewport = Vec2::new(size[0].max(1) as f32, size[1].max(1) as f32);
        // The key light sits above and to the left of the eye, a little in front of it.
        let light = (camera.right() * -0.55 + camera.screen_up() * 0.7 + camera.backward() * 0.45)
            .normalize_or(Vec3::Y);
        let v4 = |v: Vec3| [v.x, v.y, v.z, 0.0];
        Self {
            clip_from_world: camera.clip_from_world(viewport).to_cols_array_2d(),
            eye: v4(camera.eye()),
            light_dir: v4(light),
            up: v4(camera.up.vector()),
            viewport: [viewport.x, viewport.y, 1.0 / viewport.x, 1.0 / viewport.y],
            grid: {
                let c = scene.grid_centre;
                [c.x, c.y, c.z, scene.grid_radius.max(1e-6)]
            },
            background_top: linear(palette::BACKGROUND_TOP),
            background_bottom: linear(palette::BACKGROUND_BOTTOM),
            params: [u32::from(encode_srgb), 0, 0, 0],
        }
    }
}

/// A vertex buffer that grows (to the next power of two) when the data outgrows it.
struct GrowBuffer {
    buffer: wgpu::Buffer,
    label: &'static str,
}

impl GrowBuffer {
    fn new(device: &wgpu::Device, label: &'static str, size: u64) -> Self {
        Self {
            buffer: Self::create(device, label, size),
            label,
        }
    }

    fn create(device: &wgpu::Device, label: &'static str, size: u64) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    fn reserve(&mut self, device: &wgpu::Device, bytes: u64) {
        if bytes > self.buffer.size() {
            let size = bytes.next_power_of_two().max(4096);
            self.buffer = Self::create(device, self.label, size);
        }
    }
}

/// Draws a [`SceneView`]: a background gradient, instanced lit solids, translucent triangles
/// and thick anti-aliased lines. Create it once per device and target format; call
/// [`Renderer::prepare`] each frame, then [`Renderer::render`] (inside your pass) or
/// [`Renderer::render_to_target`].
pub struct Renderer {
    colour_format: wgpu::TextureFormat,
    sample_count: u32,
    frame_buffer: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    background: wgpu::RenderPipeline,
    solids: wgpu::RenderPipeline,
    tris: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    unit_meshes: wgpu::Buffer,
    mesh_ranges: [Range<u32>; MeshKind::COUNT],
    instances: GrowBuffer,
    /// Per mesh kind: byte offset into `instances` and instance count.
    instance_spans: [(u64, u32); MeshKind::COUNT],
    line_buffer: GrowBuffer,
    line_count: u32,
    tri_buffer: GrowBuffer,
    tri_vertex_count: u32,
    /// The skinning pipeline (and its translucent twin, for collision geometry), when the
    /// device can skin.
    skin: Option<(wgpu::RenderPipeline, SkinResources)>,
    skin_translucent: Option<wgpu::RenderPipeline>,
    /// The uploaded model (see [`Renderer::set_model`]).
    model: Option<GpuModel>,
    /// Draw the model this frame (set by [`Renderer::prepare`]).
    draw_model: bool,
    /// Draw the model's collision geometry this frame.
    draw_collision: bool,
}

/// Whether `adapter` runs the skinning shader: it reads its matrices from a storage buffer in
/// the vertex stage, which WebGL2-class GL devices lack.
#[must_use]
pub fn gpu_skinning_supported(adapter: &wgpu::Adapter, device: &wgpu::Device) -> bool {
    adapter
        .get_downlevel_capabilities()
        .flags
        .contains(wgpu::DownlevelFlags::VERTEX_STORAGE)
        && device.limits().max_storage_buffers_per_shader_stage >= 1
        && device.limits().max_bind_groups >= 3
}

/// The per-frame uniform buffer, its bind group layout (group 0 of every pipeline) and its
/// bind group.
fn frame_bindings(device: &wgpu::Device) -> (wgpu::Buffer, wgpu::BindGroupLayout, wgpu::BindGroup) {
    let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("ik frame uniforms"),
        size: std::mem::size_of::<FrameUniforms>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let layout =
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ik frame layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(
                        std::mem::size_of::<FrameUniforms>() as u64
                    ),
                },
                count: None,
            }],
        });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("ik frame bind group"),
        layout: &layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: frame_buffer.as_entire_binding(),
        }],
    });
    (frame_buffer, layout, bind_group)
}

impl Renderer {
    /// A renderer drawing into `colour_format` targets without multisampling.
    #[must_use]
    pub fn new(device: &wgpu::Device, colour_format: wgpu::TextureFormat) -> Self {
        Self::with_samples(device, colour_format, 1)
    }

    /// A renderer drawing into `colour_format` targets with `sample_count` samples (1 or 4;
    /// the pass's depth attachment must have the same count). It draws no meshes: use
    /// [`Renderer::for_adapter`] for a renderer that skins them.
    #[must_use]
    pub fn with_samples(
        device: &wgpu::Device,
        colour_format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Self {
        Self::build(device, None, colour_format, sample_count)
    }

    /// Like [`Renderer::with_samples`], drawing meshes too: skinned in the vertex shader when
    /// `adapter` supports it ([`gpu_skinning_supported`]), else on the CPU
    /// ([`Renderer::gpu_skinning`] says which).
    #[must_use]
    pub fn for_adapter(
        adapter: &wgpu::Adapter,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        colour_format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Self {
        Self::for_adapter_on(
            adapter,
            device,
            queue,
            colour_format,
            sample_count,
            SkinPath::Gpu,
        )
    }

    /// [`Renderer::for_adapter`] with the skinning path chosen (`Gpu` falls back to `Cpu` where
    /// the adapter cannot; `Cpu` is always honoured — the tests compare the two).
    #[must_use]
    pub fn for_adapter_on(
        adapter: &wgpu::Adapter,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        colour_format: wgpu::TextureFormat,
        sample_count: u32,
        path: SkinPath,
    ) -> Self {
        let path = match path {
            SkinPath::Gpu if gpu_skinning_supported(adapter, device) => SkinPath::Gpu,
            _ => SkinPath::Cpu,
        };
        Self::build(device, Some((queue, path)), colour_format, sample_count)
    }

    fn build(
        device: &wgpu::Device,
        skin_queue: Option<(&wgpu::Queue, SkinPath)>,
        colour_format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Self {
        let sample_count = sample_count.max(1);
        let (frame_buffer, layout, bind_group) = frame_bindings(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ik pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let target = Target {
            colour_format,
            sample_count,
        };
        let [background, solids, tris, lines] = scene_pipelines(device, &pipeline_layout, target);
        let skin = skin_queue.map(|(queue, path)| {
            let resources = SkinResources::new(device, queue, path);
            (
                skin_pipeline(device, &layout, &resources, target, false),
                resources,
            )
        });
        let skin_translucent = skin
            .as_ref()
            .map(|(_, resources)| skin_pipeline(device, &layout, resources, target, true));

        let (vertices, mesh_ranges) = build_meshes();
        let unit_meshes = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("ik unit meshes"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });

        Self {
            colour_format,
            sample_count,
            frame_buffer,
            bind_group,
            background,
            solids,
            tris,
            lines,
            unit_meshes,
            mesh_ranges,
            instances: GrowBuffer::new(device, "ik mesh instances", 64 * 256),
            instance_spans: [(0, 0); MeshKind::COUNT],
            line_buffer: GrowBuffer::new(device, "ik lines", 40 * 1024),
            line_count: 0,
            tri_buffer: GrowBuffer::new(device, "ik translucent triangles", 16 * 1024),
            tri_vertex_count: 0,
            skin,
            skin_translucent,
            model: None,
            draw_model: false,
            draw_collision: false,
        }
    }

    /// Whether this renderer skins meshes in the vertex shader (see [`Renderer::for_adapter`]).
    #[must_use]
    pub fn gpu_skinning(&self) -> bool {
        self.skin
            .as_ref()
            .is_some_and(|(_, r)| r.path == SkinPath::Gpu)
    }

    /// Uploads `model`'s geometry and textures (once per model: nothing happens when it is the
    /// one already uploaded); `None` removes it. A renderer that draws no meshes ignores it. A
    /// model larger than the device's buffers allow is refused (the message says which limit);
    /// wrap the call in an error scope to catch out-of-memory as well.
    pub fn set_model(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        model: Option<&MeshModel>,
    ) -> Result<(), String> {
        let Some((_, resources)) = &self.skin else {
            return Ok(());
        };
        match model {
            Some(m) if self.model.as_ref().is_some_and(|g| g.id == m.id) => Ok(()),
            _ => {
                // the new model has no pose until the next prepare
                self.draw_model = false;
                self.model = None;
                if let Some(m) = model {
                    self.model = Some(resources.upload(device, queue, m)?);
                }
                Ok(())
            }
        }
    }

    /// The id of the uploaded model, if any.
    #[must_use]
    pub fn model_id(&self) -> Option<u64> {
        self.model.as_ref().map(|m| m.id)
    }

    /// The colour format the pipelines were built for.
    #[must_use]
    pub fn colour_format(&self) -> wgpu::TextureFormat {
        self.colour_format
    }

    /// The sample count the pipelines were built for.
    #[must_use]
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// Uploads `scene` and the camera for a viewport of `size` pixels. Buffers grow when the
    /// scene does and are reused otherwise.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &SceneView,
        camera: &Camera,
        size: [u32; 2],
    ) {
        let uniforms = FrameUniforms::new(scene, camera, size, !self.colour_format.is_srgb());
        queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&uniforms));

        let stride = std::mem::size_of::<MeshInstance>() as u64;
        let total: usize = scene.meshes.iter().map(Vec::len).sum();
        self.instances.reserve(device, total as u64 * stride);
        let mut offset = 0u64;
        for kind in MeshKind::ALL {
            let list = &scene.meshes[kind.index()];
            if !list.is_empty() {
                queue.write_buffer(&self.instances.buffer, offset, bytemuck::cast_slice(list));
            }
            self.instance_spans[kind.index()] = (offset, list.len() as u32);
            offset += list.len() as u64 * stride;
        }

        self.line_buffer
            .reserve(device, std::mem::size_of_val(scene.lines.as_slice()) as u64);
        if !scene.lines.is_empty() {
            queue.write_buffer(
                &self.line_buffer.buffer,
                0,
                bytemuck::cast_slice(&scene.lines),
            );
        }
        self.line_count = scene.lines.len() as u32;

        let tris = &scene.tris[..scene.tris.len() / 3 * 3];
        self.tri_buffer
            .reserve(device, std::mem::size_of_val(tris) as u64);
        if !tris.is_empty() {
            queue.write_buffer(&self.tri_buffer.buffer, 0, bytemuck::cast_slice(tris));
        }
        self.tri_vertex_count = tris.len() as u32;

        self.draw_model = false;
        self.draw_collision = scene.options.show_collision;
        if let Some(model) = &mut self.model {
            let shown = scene.options.view != ViewMode::Skeleton;
            if shown && model.palette_len > 0 && scene.skin_palette.len() == model.palette_len {
                model.pose(queue, &scene.skin_palette);
                self.draw_model = true;
            }
        }
    }

    /// Records the draws into `pass`, whose colour attachment has [`Renderer::colour_format`]
    /// and whose depth attachment is [`DEPTH_FORMAT`] (both with [`Renderer::sample_count`]
    /// samples). The background covers the whole target; clear depth to 1.
    pub fn render(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_pipeline(&self.background);
        pass.draw(0..3, 0..1);

        if let (true, Some((pipeline, _)), Some(model)) = (self.draw_model, &self.skin, &self.model)
        {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, &model.palette_group, &[]);
            pass.set_vertex_buffer(0, model.vertices.slice(..));
            pass.set_index_buffer(model.indices.slice(..), wgpu::IndexFormat::Uint32);
            for d in model.draws.iter().filter(|d| !d.collision) {
                if let Some(material) = model.materials.get(d.material) {
                    pass.set_bind_group(2, material, &[]);
                    pass.draw_indexed(d.first_index..d.first_index + d.index_count, 0, 0..1);
                }
            }
        }

        pass.set_pipeline(&self.solids);
        pass.set_vertex_buffer(0, self.unit_meshes.slice(..));
        for kind in MeshKind::ALL {
            let (offset, count) = self.instance_spans[kind.index()];
            if count == 0 {
                continue;
            }
            // Offsetting the binding instead of using first_instance keeps GLES happy.
            pass.set_vertex_buffer(1, self.instances.buffer.slice(offset..));
            pass.draw(self.mesh_ranges[kind.index()].clone(), 0..count);
        }

        if let (true, true, Some(pipeline), Some(model)) = (
            self.draw_model,
            self.draw_collision,
            &self.skin_translucent,
            &self.model,
        ) {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, &model.palette_group, &[]);
            pass.set_vertex_buffer(0, model.vertices.slice(..));
            pass.set_index_buffer(model.indices.slice(..), wgpu::IndexFormat::Uint32);
            for d in model.draws.iter().filter(|d| d.collision) {
                if let Some(material) = model.materials.get(d.material) {
                    pass.set_bind_group(2, material, &[]);
                    pass.draw_indexed(d.first_index..d.first_index + d.index_count, 0, 0..1);
                }
            }
        }

        if self.tri_vertex_count > 0 {
            pass.set_pipeline(&self.tris);
            pass.set_vertex_buffer(0, self.tri_buffer.buffer.slice(..));
            pass.draw(0..self.tri_vertex_count, 0..1);
        }

        if self.line_count > 0 {
            pass.set_pipeline(&self.lines);
            pass.set_vertex_buffer(0, self.line_buffer.buffer.slice(..));
            pass.draw(0..6, 0..self.line_count);
        }
    }

    /// Begins a pass on `target` (clearing colour and depth), records [`Renderer::render`] and
    /// ends it. The target's sample count must match the renderer's.
    pub fn render_to_target(&self, encoder: &mut wgpu::CommandEncoder, target: &ViewportTarget) {
        let clear = linear(palette::BACKGROUND_BOTTOM);
        let (view, resolve) = match &target.msaa_view {
            Some(msaa) => (msaa, Some(&target.colour_view)),
            None => (&target.colour_view, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("ik viewport"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: f64::from(clear[0]),
                        g: f64::from(clear[1]),
                        b: f64::from(clear[2]),
                        a: 1.0,
                    }),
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
        self.render(&mut pass);
    }
}

/// The viewport's own colour + depth textures: render the scene here, then show
/// [`ViewportTarget::colour_view`] as an image (e.g. register it with egui-wgpu's
/// `register_native_texture`, which wants [`ViewportTarget::COLOUR_FORMAT`]).
pub struct ViewportTarget {
    colour: wgpu::Texture,
    colour_view: wgpu::TextureView,
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
    size: [u32; 2],
    sample_count: u32,
}

impl ViewportTarget {
    /// Colour format: plain `Rgba8Unorm` holding sRGB-encoded values (the renderer encodes),
    /// which is what egui samples its textures as.
    pub const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

    /// Textures of `size` pixels (each side clamped to `1..=max_texture_dimension_2d`), with
    /// `sample_count` samples (1 = no MSAA; otherwise an MSAA colour texture resolves into
    /// the sampled one).
    #[must_use]
    pub fn new(device: &wgpu::Device, size: [u32; 2], sample_count: u32) -> Self {
        let max = device.limits().max_texture_dimension_2d.max(1);
        let size = [size[0].clamp(1, max), size[1].clamp(1, max)];
        let sample_count = sample_count.max(1);
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let texture = |label: &'static str, format, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let colour = texture(
            "ik viewport colour",
            Self::COLOUR_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
        );
        let msaa_view = (sample_count > 1).then(|| {
            texture(
                "ik viewport colour (msaa)",
                Self::COLOUR_FORMAT,
                sample_count,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&wgpu::TextureViewDescriptor::default())
        });
        let depth = texture(
            "ik viewport depth",
            DEPTH_FORMAT,
            sample_count,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        Self {
            colour_view: colour.create_view(&wgpu::TextureViewDescriptor::default()),
            colour,
            msaa_view,
            depth_view: depth.create_view(&wgpu::TextureViewDescriptor::default()),
            size,
            sample_count,
        }
    }

    /// Recreates the textures when `size` (clamped as in [`ViewportTarget::new`]) differs from
    /// the current one; returns whether it did (then re-register the colour view wherever it
    /// is shown).
    pub fn resize(&mut self, device: &wgpu::Device, size: [u32; 2]) -> bool {
        let max = device.limits().max_texture_dimension_2d.max(1);
        let size = [size[0].clamp(1, max), size[1].clamp(1, max)];
        if size == self.size {
            return false;
        }
        *self = Self::new(device, size, self.sample_count);
        true
    }

    /// Size in pixels.
    #[must_use]
    pub fn size(&self) -> [u32; 2] {
        self.size
    }

    /// Sample count of the colour attachment and the depth texture.
    #[must_use]
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// The single-sample colour texture (the one to show or read back).
    #[must_use]
    pub fn texture(&self) -> &wgpu::Texture {
        &self.colour
    }

    /// A view of [`ViewportTarget::texture`].
    #[must_use]
    pub fn colour_view(&self) -> &wgpu::TextureView {
        &self.colour_view
    }

    /// The depth texture's view.
    #[must_use]
    pub fn depth_view(&self) -> &wgpu::TextureView {
        &self.depth_view
    }
}
