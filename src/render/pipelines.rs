//! The render pipelines: the scene's (background, solids, translucent triangles, lines) and the
//! skinned meshes', built from one [`PipelineSpec`] each.

use super::mesh::Vertex;
use super::model::{PreskinnedVertex, SkinVertex};
use super::renderer::DEPTH_FORMAT;
use super::scene::{LineInstance, MeshInstance, TriVertex};
use super::skin_gpu::{
    SkinPath, SkinResources, PRESKINNED_VERTEX_ATTRIBUTES, SKIN_VERTEX_ATTRIBUTES,
};

const MESH_VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
const MESH_INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 5] = wgpu::vertex_attr_array![
    2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Unorm8x4, 6 => Uint32
];
const LINE_ATTRIBUTES: [wgpu::VertexAttribute; 6] = wgpu::vertex_attr_array![
    0 => Float32x3, 1 => Float32, 2 => Float32x3, 3 => Uint32, 4 => Unorm8x4, 5 => Float32
];
const TRI_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Unorm8x4];

/// Colour blending for translucent geometry; keeps the target's alpha at 1 over an opaque
/// background.
const BLEND: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::SrcAlpha,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent::OVER,
};

struct PipelineSpec<'a> {
    label: &'static str,
    layout: &'a wgpu::PipelineLayout,
    module: &'a wgpu::ShaderModule,
    vs: &'static str,
    fs: &'static str,
    buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    cull: Option<wgpu::Face>,
    depth_write: bool,
    depth_compare: wgpu::CompareFunction,
    blend: Option<wgpu::BlendState>,
}

/// What a pipeline draws into: the colour format and the sample count.
#[derive(Clone, Copy)]
pub(super) struct Target {
    pub colour_format: wgpu::TextureFormat,
    pub sample_count: u32,
}

/// A triangle-list pipeline as `spec` says, drawing into `target` with [`DEPTH_FORMAT`] depth.
fn create_pipeline(
    device: &wgpu::Device,
    target: Target,
    spec: PipelineSpec<'_>,
) -> wgpu::RenderPipeline {
    let Target {
        colour_format,
        sample_count,
    } = target;
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.label),
        layout: Some(spec.layout),
        vertex: wgpu::VertexState {
            module: spec.module,
            entry_point: Some(spec.vs),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: spec.buffers,
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            strip_index_format: None,
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: spec.cull,
            unclipped_depth: false,
            polygon_mode: wgpu::PolygonMode::Fill,
            conservative: false,
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(spec.depth_write),
            depth_compare: Some(spec.depth_compare),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: sample_count,
            mask: !0,
            alpha_to_coverage_enabled: false,
        },
        fragment: Some(wgpu::FragmentState {
            module: spec.module,
            entry_point: Some(spec.fs),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: colour_format,
                blend: spec.blend,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A shader module from WGSL source.
fn shader_module(
    device: &wgpu::Device,
    label: &'static str,
    source: &'static str,
) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

/// The scene's pipelines: background, solids, translucent triangles and lines.
pub(super) fn scene_pipelines(
    device: &wgpu::Device,
    pipeline_layout: &wgpu::PipelineLayout,
    target: Target,
) -> [wgpu::RenderPipeline; 4] {
    let background_module = shader_module(device, "background.wgsl", super::BACKGROUND_WGSL);
    let mesh_module = shader_module(device, "mesh.wgsl", super::MESH_WGSL);
    let line_module = shader_module(device, "line.wgsl", super::LINE_WGSL);
    let pipeline = |spec: PipelineSpec<'_>| create_pipeline(device, target, spec);
    let background = pipeline(PipelineSpec {
        label: "ik background",
        layout: pipeline_layout,
        module: &background_module,
        vs: "vs_main",
        fs: "fs_main",
        buffers: &[],
        cull: None,
        depth_write: false,
        depth_compare: wgpu::CompareFunction::Always,
        blend: None,
    });
    let solids = pipeline(PipelineSpec {
        label: "ik solids",
        layout: pipeline_layout,
        module: &mesh_module,
        vs: "vs_solid",
        fs: "fs_solid",
        buffers: &[
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &MESH_VERTEX_ATTRIBUTES,
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<MeshInstance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &MESH_INSTANCE_ATTRIBUTES,
            }),
        ],
        cull: Some(wgpu::Face::Back),
        depth_write: true,
        depth_compare: wgpu::CompareFunction::Less,
        blend: None,
    });
    let tris = pipeline(PipelineSpec {
        label: "ik translucent triangles",
        layout: pipeline_layout,
        module: &mesh_module,
        vs: "vs_tri",
        fs: "fs_tri",
        buffers: &[Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<TriVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &TRI_ATTRIBUTES,
        })],
        cull: None,
        depth_write: false,
        depth_compare: wgpu::CompareFunction::LessEqual,
        blend: Some(BLEND),
    });
    let lines = pipeline(PipelineSpec {
        label: "ik lines",
        layout: pipeline_layout,
        module: &line_module,
        vs: "vs_line",
        fs: "fs_line",
        buffers: &[Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineInstance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &LINE_ATTRIBUTES,
        })],
        cull: None,
        depth_write: false,
        depth_compare: wgpu::CompareFunction::LessEqual,
        blend: Some(BLEND),
    });

    [background, solids, tris, lines]
}

/// The skinned-mesh pipeline for `resources`' path; `frame_layout` is group 0. Translucent:
/// blended over what is drawn, without writing depth (collision geometry).
pub(super) fn skin_pipeline(
    device: &wgpu::Device,
    frame_layout: &wgpu::BindGroupLayout,
    resources: &SkinResources,
    target: Target,
    translucent: bool,
) -> wgpu::RenderPipeline {
    let module = shader_module(device, "skin.wgsl", super::SKIN_WGSL);
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("ik skin pipeline layout"),
        bind_group_layouts: &[
            Some(frame_layout),
            Some(&resources.palette_layout),
            Some(&resources.material_layout),
        ],
        immediate_size: 0,
    });
    create_pipeline(
        device,
        target,
        PipelineSpec {
            label: if translucent {
                "ik translucent meshes"
            } else {
                "ik skinned meshes"
            },
            layout: &layout,
            module: &module,
            vs: match resources.path {
                SkinPath::Gpu => "vs_skin",
                SkinPath::Cpu => "vs_preskinned",
            },
            fs: if translucent {
                "fs_skin_translucent"
            } else {
                "fs_skin"
            },
            buffers: &[Some(match resources.path {
                SkinPath::Gpu => wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<SkinVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &SKIN_VERTEX_ATTRIBUTES,
                },
                SkinPath::Cpu => wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<PreskinnedVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &PRESKINNED_VERTEX_ATTRIBUTES,
                },
            })],
            // Files mix windings (negative scale, double-sided materials): lit from
            // both sides, nothing culled.
            cull: None,
            depth_write: !translucent,
            depth_compare: if translucent {
                wgpu::CompareFunction::LessEqual
            } else {
                wgpu::CompareFunction::Less
            },
            blend: translucent.then_some(BLEND),
        },
    )
}
