//! The GPU side of [`MeshModel`]: the skinning pipeline's bind group layouts, and a model's
//! vertex, index and palette buffers, textures and per-material bind groups.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::model::{
    skin_vertices, MeshDraw, MeshMaterial, MeshModel, MeshTexture, PreskinnedVertex, SkinVertex,
};

/// `struct Material` in `shaders/skin.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct MaterialUniform {
    /// Base colour factor (linear RGBA).
    pub base_color: [f32; 4],
    /// x: 1 when double-sided (else back faces are discarded).
    pub params: [u32; 4],
}

pub(super) const PRESKINNED_VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 4] = wgpu::vertex_attr_array![
    0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32
];

pub(super) const SKIN_VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 7] = wgpu::vertex_attr_array![
    0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Uint32x4, 4 => Uint32x4,
    5 => Float32x4, 6 => Float32x4
];

/// Layouts and shared objects of the skinning pipeline.
pub(super) struct SkinResources {
    pub path: SkinPath,
    pub palette_layout: wgpu::BindGroupLayout,
    pub material_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    white: wgpu::TextureView,
}

/// Where vertices are skinned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SkinPath {
    /// In the vertex shader, from the palette in a storage buffer.
    Gpu,
    /// On the CPU each frame (the same arithmetic), uploading the skinned vertices: for devices
    /// without storage buffers in the vertex stage.
    Cpu,
}

/// The CPU path's state: the model's vertices and the skinned ones.
pub(super) struct CpuSkin {
    source: Vec<SkinVertex>,
    skinned: Vec<PreskinnedVertex>,
}

/// A model on the GPU.
pub(super) struct GpuModel {
    pub id: u64,
    /// `SkinVertex`es (GPU path) or `PreskinnedVertex`es rewritten each frame (CPU path).
    pub vertices: wgpu::Buffer,
    pub cpu: Option<CpuSkin>,
    pub indices: wgpu::Buffer,
    pub draws: Vec<MeshDraw>,
    pub materials: Vec<wgpu::BindGroup>,
    pub palette: wgpu::Buffer,
    pub palette_group: wgpu::BindGroup,
    pub palette_len: usize,
}

const PALETTE_STRIDE: u64 = 64;

impl GpuModel {
    /// Brings the model to the pose `palette` describes: the palette into its storage buffer,
    /// or (CPU path) the vertices skinned here and uploaded.
    pub fn pose(&mut self, queue: &wgpu::Queue, palette: &[[[f32; 4]; 4]]) {
        match &mut self.cpu {
            None => queue.write_buffer(&self.palette, 0, bytemuck::cast_slice(palette)),
            Some(cpu) => {
                skin_vertices(&cpu.source, palette, &mut cpu.skinned);
                if !cpu.skinned.is_empty() {
                    queue.write_buffer(&self.vertices, 0, bytemuck::cast_slice(&cpu.skinned));
                }
            }
        }
    }
}

impl SkinResources {
    /// The layouts and shared objects for skinning on `path` (the CPU path's palette layout is
    /// empty: its vertex shader reads no storage buffer).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, path: SkinPath) -> Self {
        let palette_entries: &[wgpu::BindGroupLayoutEntry] = match path {
            SkinPath::Gpu => &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(PALETTE_STRIDE),
                },
                count: None,
            }],
            SkinPath::Cpu => &[],
        };
        let palette_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ik skin palette layout"),
            entries: palette_entries,
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ik skin material layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(
                            std::mem::size_of::<MaterialUniform>() as u64,
                        ),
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
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("ik base colour sampler"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let white = device
            .create_texture_with_data(
                queue,
                &wgpu::TextureDescriptor {
                    label: Some("ik white texel"),
                    size: wgpu::Extent3d {
                        width: 1,
                        height: 1,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::Rgba8UnormSrgb,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                },
                wgpu::util::TextureDataOrder::LayerMajor,
                &[255, 255, 255, 255],
            )
            .create_view(&wgpu::TextureViewDescriptor::default());
        Self {
            path,
            palette_layout,
            material_layout,
            sampler,
            white,
        }
    }

    /// Uploads `model`: geometry, textures (with their mips), materials and a palette buffer.
    pub fn upload(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        model: &MeshModel,
    ) -> Result<GpuModel, String> {
        self.check_limits(device, model)?;
        let (vertices, cpu) = self.vertex_buffer(device, model);
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("ik model indices"),
            contents: if model.indices.is_empty() {
                &[0u8; 12]
            } else {
                bytemuck::cast_slice(&model.indices)
            },
            usage: wgpu::BufferUsages::INDEX,
        });
        let max_side = device.limits().max_texture_dimension_2d;
        let textures: Vec<Option<wgpu::TextureView>> = model
            .textures
            .iter()
            .map(|t| upload_texture(device, queue, t, max_side))
            .collect();
        let materials = model
            .materials
            .iter()
            .map(|m| self.material_group(device, m, &textures))
            .collect();
        let palette_len = model.palette_len().max(1);
        let palette = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ik skin palette"),
            size: palette_len as u64 * PALETTE_STRIDE,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let palette_entry = [wgpu::BindGroupEntry {
            binding: 0,
            resource: palette.as_entire_binding(),
        }];
        let palette_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ik skin palette bind group"),
            layout: &self.palette_layout,
            entries: match self.path {
                SkinPath::Gpu => &palette_entry,
                SkinPath::Cpu => &[],
            },
        });
        Ok(GpuModel {
            id: model.id,
            vertices,
            cpu,
            indices,
            draws: model.draws.clone(),
            materials,
            palette,
            palette_group,
            palette_len: model.palette_len(),
        })
    }

    /// Whether `model`'s vertex, index and palette buffers fit this device; if not, which
    /// does not.
    fn check_limits(&self, device: &wgpu::Device, model: &MeshModel) -> Result<(), String> {
        let limits = device.limits();
        let vertex_size = match self.path {
            SkinPath::Gpu => std::mem::size_of::<SkinVertex>(),
            SkinPath::Cpu => std::mem::size_of::<PreskinnedVertex>(),
        } as u64;
        let needs = [
            (
                "vertex",
                model.vertices.len() as u64 * vertex_size,
                limits.max_buffer_size,
            ),
            (
                "index",
                model.indices.len() as u64 * 4,
                limits.max_buffer_size,
            ),
            (
                "palette",
                model.palette_len() as u64 * PALETTE_STRIDE,
                match self.path {
                    SkinPath::Gpu => limits.max_storage_buffer_binding_size,
                    SkinPath::Cpu => limits.max_buffer_size,
                },
            ),
        ];
        for (what, bytes, max) in needs {
            if bytes > max {
                return Err(format!(
                    "the mesh needs a {bytes}-byte {what} buffer; this GPU allows {max}"
                ));
            }
        }
        Ok(())
    }

    /// The model's vertex buffer: its `SkinVertex`es (GPU path), or room for the vertices the
    /// CPU skins each frame, with what that needs.
    fn vertex_buffer(
        &self,
        device: &wgpu::Device,
        model: &MeshModel,
    ) -> (wgpu::Buffer, Option<CpuSkin>) {
        match self.path {
            SkinPath::Gpu => (
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("ik model vertices"),
                    contents: if model.vertices.is_empty() {
                        &[0u8; std::mem::size_of::<SkinVertex>()]
                    } else {
                        bytemuck::cast_slice(&model.vertices)
                    },
                    usage: wgpu::BufferUsages::VERTEX,
                }),
                None,
            ),
            SkinPath::Cpu => (
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("ik model vertices (skinned on the CPU)"),
                    size: (model.vertices.len().max(1) * std::mem::size_of::<PreskinnedVertex>())
                        as u64,
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                Some(CpuSkin {
                    source: model.vertices.clone(),
                    skinned: Vec::with_capacity(model.vertices.len()),
                }),
            ),
        }
    }

    /// The bind group of material `m`: its uniform, its texture (from `textures`; white
    /// without one) and the sampler.
    fn material_group(
        &self,
        device: &wgpu::Device,
        m: &MeshMaterial,
        textures: &[Option<wgpu::TextureView>],
    ) -> wgpu::BindGroup {
        let own = m
            .texture
            .and_then(|t| textures.get(t))
            .and_then(Option::as_ref);
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("ik material"),
            contents: bytemuck::bytes_of(&MaterialUniform {
                base_color: m.base_color,
                params: [u32::from(m.double_sided), 0, 0, 0],
            }),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ik material bind group"),
            layout: &self.material_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(own.unwrap_or(&self.white)),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        })
    }
}

/// Uploads texture `t` with its mip levels, leaving out levels larger than `max_side`; `None`
/// when none is small enough.
fn upload_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    t: &MeshTexture,
    max_side: u32,
) -> Option<wgpu::TextureView> {
    // Skip levels larger than the device allows.
    let levels: Vec<_> = t
        .levels
        .iter()
        .skip_while(|l| l.width() > max_side || l.height() > max_side)
        .collect();
    let first = levels.first()?;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("ik base colour"),
        size: wgpu::Extent3d {
            width: first.width(),
            height: first.height(),
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (mip, level) in levels.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: mip as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            level.as_raw(),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * level.width()),
                rows_per_image: Some(level.height()),
            },
            wgpu::Extent3d {
                width: level.width(),
                height: level.height(),
                depth_or_array_layers: 1,
            },
        );
    }
    Some(texture.create_view(&wgpu::TextureViewDescriptor::default()))
}
