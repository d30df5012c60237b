//! The 3D viewport: our wgpu renderer drawing into its own colour + depth texture, shown as an
//! egui image; orbit / pan / zoom camera; picking; dragging goal handles.
//!
//! | input | action |
//! |---|---|
//! | left-drag on empty space | orbit |
//! | middle-drag, or Shift + left-drag | pan |
//! | wheel | zoom (while dragging a goal: move it in depth) |
//! | left-drag a goal sphere | move it in the view plane (or the ground plane, or the bone's axes) |
//! | left-drag a goal arrow, or hold X / Y / Z while dragging | move it along that world axis |
//! | click | select a goal, a joint or a bone's joint (empty space clears) |
//! | F | frame the rig |

use glam::{DVec3, Vec2, Vec3};

use super::command::Command;
use super::document::{Document, GoalMode, Selection};
use super::lab::LabOverlay;
use super::{DragPlane, EditOptions};
use crate::render::{
    guess_up, pick, Axis, Camera, GoalMarker, Highlights, PickTarget, Renderer, SceneView, Up,
    ViewMode, ViewportTarget,
};

/// GPU resources of the viewport (absent when the app runs without wgpu).
struct Gpu {
    state: egui_wgpu::RenderState,
    renderer: Renderer,
    target: ViewportTarget,
    texture: egui::TextureId,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Drag {
    Orbit,
    Pan,
    Goal {
        goal: usize,
        /// Constraint from the grabbed arrow (keys X/Y/Z override it while held).
        axis: Option<Axis>,
        /// Goal position when the drag (or its current constraint) began.
        start: Vec3,
        /// The view plane the free drag moves in, through `start` (moved by the wheel).
        plane_point: Vec3,
        plane_normal: Vec3,
        /// Offset from the grabbed point on the plane to the goal.
        grab: Vec3,
        /// Axis parameter of the grab point when an axis constraint began.
        axis_grab: f32,
        /// The constraint in force last frame (to re-anchor when it changes).
        last_axis: Option<Axis>,
        /// A plane the chase's chain moves in (a planar arm): the free drag stays in it.
        chain_plane: Option<(Vec3, Vec3)>,
    },
    /// Turning a pose goal by one of its rings.
    Rotate {
        goal: usize,
        /// The world axis turned about.
        axis: Vec3,
        /// The goal's orientation when the drag began.
        start: glam::DQuat,
        /// The pointer's angle about the axis when the drag began.
        start_angle: f32,
    },
}

/// The angle step of a rotation drag with Shift held (15°).
const ROTATION_STEP: f32 = std::f32::consts::PI / 12.0;

/// The keys and wheel the viewport reads each frame.
#[derive(Clone, Copy, Debug)]
struct Keys {
    shift: bool,
    /// Ctrl (Cmd on macOS): snapping.
    ctrl: bool,
    /// Wheel, in points.
    scroll: f32,
    /// An axis held down (X / Y / Z).
    axis: Option<Axis>,
    /// F was pressed.
    frame: bool,
}

/// What the viewport's input produced this frame.
#[derive(Debug, Default)]
pub struct ViewportInput {
    pub commands: Vec<Command>,
    /// A goal is being dragged (IK keeps chasing).
    pub dragging: bool,
    /// The camera moved (one more frame to draw).
    pub animating: bool,
}

/// Framing the rig again while the viewport settles to its size (the panels take a few frames
/// to lay out).
#[derive(Debug, Clone, Copy)]
struct Framing {
    /// Frames left in which a change of the viewport's size frames the rig again.
    settle: u8,
    /// The viewport's rectangle when the rig was last framed.
    framed_for: egui::Rect,
}

/// The goal handles of a frame.
#[derive(Debug, Default)]
struct GoalHandles {
    markers: Vec<GoalMarker>,
    /// The document's goal index of each marker.
    goal_of: Vec<usize>,
    /// Per goal of the document: marked unreachable by the chase.
    unreachable: Vec<bool>,
}

/// The viewport widget's state.
pub struct Viewport {
    pub camera: Camera,
    /// Ctrl is held during a goal drag: the goal snaps to the grid (the status bar says so).
    pub snapping: bool,
    /// Framing the rig again while the viewport settles to its size.
    framing: Framing,
    gpu: Option<Gpu>,
    scene: SceneView,
    /// The goal handles drawn this frame.
    handles: GoalHandles,
    drag: Option<Drag>,
    hovered: Option<PickTarget>,
    /// Where the viewport was drawn last (points).
    rect: egui::Rect,
    /// Whether it has once been drawn with its framing settled ([`Self::has_settled`]).
    settled: bool,
    /// What the solver lab adds to the scene (filled by the app after each IK step).
    pub lab: LabOverlay,
    /// What to draw of a rig with a mesh (rigs without one always show their skeleton).
    pub view: ViewMode,
    /// A robot's collision geometry, translucent (View → Collision geometry).
    pub show_collision: bool,
    /// Why the document's mesh could not be uploaded, if it could not.
    pub mesh_error: Option<String>,
    /// The model id the GPU refused (not retried every frame).
    refused_model: Option<u64>,
}

fn v3(d: DVec3) -> Vec3 {
    d.as_vec3()
}

fn key_axis(i: &egui::InputState) -> Option<Axis> {
    if i.key_down(egui::Key::X) {
        Some(Axis::X)
    } else if i.key_down(egui::Key::Y) {
        Some(Axis::Y)
    } else if i.key_down(egui::Key::Z) {
        Some(Axis::Z)
    } else {
        None
    }
}

/// The angle (about `axis`, through `centre`) at which `ray` crosses the plane of a ring.
fn ring_angle(ray: crate::render::Ray, centre: Vec3, axis: Vec3) -> Option<f32> {
    let hit = ray.hit_plane(centre, axis)?;
    let (u, v) = axis.normalize_or(Vec3::Y).any_orthonormal_pair();
    let d = hit - centre;
    (d.length() > 1e-9).then(|| d.dot(v).atan2(d.dot(u)))
}

/// `p` on the grid of `step`: in `plane` (a point and a normal) when given, so the snapped point
/// stays in it, else along the world axes.
fn snap_to_grid(p: Vec3, step: f32, plane: Option<(Vec3, Vec3)>) -> Vec3 {
    let step = step.max(1e-6);
    let snapped = (p / step).round() * step;
    match plane {
        Some((o, n)) => {
            let n = n.normalize_or(Vec3::Y);
            snapped - n * (snapped - o).dot(n)
        }
        None => snapped,
    }
}

/// The plane a goal's chain moves its effector in, when every joint of the chain turns about
/// one world axis (a planar arm): through the chain's top joint, facing that axis.
fn chain_plane(doc: &Document, goal: usize) -> Option<(Vec3, Vec3)> {
    use crate::kinematics::JointKind;
    let g = doc.goals.get(goal)?;
    let rig = doc.rig();
    let movers = crate::ik::body::chain_movers(rig, g.effector, g.root);
    let mut axis: Option<glam::DVec3> = None;
    // (a mimic follower among the movers turns like the pin it is)
    for &j in &movers {
        let JointKind::Revolute { axis: a, .. } = rig.joint(j).kind.moves_like() else {
            return None;
        };
        let w = (doc.frames()[j] * a).normalize_or_zero();
        match axis {
            None => axis = Some(w),
            Some(b) if b.cross(w).length() < 1e-6 => {}
            Some(_) => return None,
        }
    }
    let axis = axis?;
    let top = *movers.last()?;
    Some((v3(doc.world()[top].translation), axis.as_vec3()))
}

impl Viewport {
    /// A viewport drawing with `render_state`'s device (none: the 3D view stays empty).
    #[must_use]
    pub fn new(render_state: Option<&egui_wgpu::RenderState>) -> Self {
        let gpu = render_state.map(|state| {
            // MSAA where it is cheap: real GPUs. Software rasterisers pay for it on the CPU.
            let samples = if state.adapter.get_info().device_type == wgpu::DeviceType::Cpu {
                1
            } else {
                4
            };
            let renderer = Renderer::for_adapter(
                &state.adapter,
                &state.device,
                &state.queue,
                ViewportTarget::COLOUR_FORMAT,
                samples,
            );
            let target = ViewportTarget::new(&state.device, [64, 64], samples);
            let texture = state.renderer.write().register_native_texture(
                &state.device,
                target.colour_view(),
                wgpu::FilterMode::Linear,
            );
            Gpu {
                state: state.clone(),
                renderer,
                target,
                texture,
            }
        });
        Self {
            camera: Camera::new(Up::Y),
            gpu,
            scene: SceneView::new(),
            handles: GoalHandles::default(),
            snapping: false,
            framing: Framing {
                settle: 0,
                framed_for: egui::Rect::NOTHING,
            },
            drag: None,
            hovered: None,
            rect: egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1280.0, 720.0)),
            settled: false,
            lab: LabOverlay::default(),
            view: ViewMode::default(),
            show_collision: false,
            mesh_error: None,
            refused_model: None,
        }
    }

    /// Whether the viewport's renderer skins meshes (`None` without a GPU).
    #[must_use]
    pub fn gpu_skinning(&self) -> Option<bool> {
        self.gpu.as_ref().map(|g| g.renderer.gpu_skinning())
    }

    /// The id of the mesh model the renderer has uploaded, if any.
    #[must_use]
    pub fn uploaded_model(&self) -> Option<u64> {
        self.gpu.as_ref().and_then(|g| g.renderer.model_id())
    }

    /// The scene as last built (read-only: for tests and tools).
    #[must_use]
    pub fn scene(&self) -> &SceneView {
        &self.scene
    }

    /// Whether the viewport renders with a GPU.
    #[must_use]
    pub fn has_gpu(&self) -> bool {
        self.gpu.is_some()
    }

    /// World units per pixel of the view at the camera's target (what "visibly" means).
    #[must_use]
    pub fn world_per_pixel(&self) -> f64 {
        f64::from(self.camera.world_per_pixel(self.size().y))
    }

    /// Which goals (the document's indices) the chase marked unreachable: drawn red.
    pub fn mark_unreachable(&mut self, marks: &[bool]) {
        self.handles.unreachable.clear();
        self.handles.unreachable.extend_from_slice(marks);
    }

    /// Points the camera at the whole rig (and picks its up axis).
    pub fn frame_rig(&mut self, doc: &Document) {
        // framed again while the window's layout settles (panels take their sizes over the
        // first frames), so the rig ends up inside the viewport that is finally shown
        self.framing.settle = 12;
        self.framing.framed_for = self.rect;
        let up = if doc.file.z_up {
            Up::Z
        } else {
            guess_up(doc.rig(), doc.world(), doc.frames())
        };
        if up != self.camera.up {
            self.camera = Camera::new(up);
        }
        self.fill_scene(doc);
        self.fill_palette(doc);
        if let (Some(model), true) = (&doc.model, self.scene.options.view.shows_mesh()) {
            if let Some((lo, hi)) = model.bounds(&self.scene.skin_palette) {
                self.scene.include_box(lo, hi);
            }
        }
        if let Some((lo, hi)) = self.scene.bounds {
            let aspect = self.rect.width() / self.rect.height().max(1.0);
            self.camera.frame_aspect(lo, hi, aspect);
        }
    }

    fn size(&self) -> Vec2 {
        Vec2::new(self.rect.width().max(1.0), self.rect.height().max(1.0))
    }

    /// The window position (points) of a world point, if it is in front of the camera.
    #[must_use]
    pub fn screen_position(&self, p: DVec3) -> Option<[f32; 2]> {
        let s = self.camera.project(v3(p), self.size())?;
        Some([self.rect.min.x + s.x, self.rect.min.y + s.y])
    }

    fn fill_scene(&mut self, doc: &Document) {
        self.handles.markers.clear();
        self.handles.goal_of.clear();
        for (k, g) in doc.goals.iter().enumerate() {
            if g.enabled {
                self.handles.markers.push(GoalMarker {
                    effector: g.effector,
                    point: g.point,
                    rings: (g.mode == GoalMode::Pose && !g.pinned && !g.pole)
                        .then_some(g.orientation),
                    position: g.position,
                    unreachable: self.handles.unreachable.get(k).copied().unwrap_or(false),
                    pole: g.pole,
                    pinned: g.pinned,
                });
                self.handles.goal_of.push(k);
            }
        }
        let to_marker = |goal: usize| self.handles.goal_of.iter().position(|&k| k == goal);
        let remap = |t: PickTarget| -> PickTarget { t };
        let active = match self.drag {
            Some(Drag::Goal { goal, axis, .. }) => to_marker(goal).map(|m| match axis {
                Some(axis) => PickTarget::GoalAxis { goal: m, axis },
                None => PickTarget::Goal(m),
            }),
            Some(Drag::Rotate { goal, .. }) => to_marker(goal).map(PickTarget::Goal),
            _ => None,
        };
        // while a goal is dragged, the chain it moves is drawn highlighted
        let chain = match self.drag {
            Some(Drag::Goal { goal, .. } | Drag::Rotate { goal, .. }) => {
                doc.goals.get(goal).map(|g| {
                    let top = g
                        .root
                        .unwrap_or_else(|| doc.rig().path_to_root(g.effector)[0]);
                    (top, g.effector)
                })
            }
            _ => None,
        };
        let selection = Highlights {
            joint: match doc.selection {
                Selection::Joint(j) => Some(j),
                _ => None,
            },
            hovered: self.hovered.map(remap),
            active,
            chain,
        };
        self.scene.options.up = self.camera.up;
        self.scene.options.view = if doc.model.is_some() {
            self.view
        } else {
            ViewMode::Skeleton
        };
        self.scene.options.show_collision = self.show_collision;
        self.scene.options.handle_radius = Some(9.0 * self.camera.world_per_pixel(self.size().y));
        self.scene.options.towards_viewer = Some(self.camera.backward());
        self.scene.fill_from_rig(
            doc.rig(),
            doc.world(),
            doc.frames(),
            &selection,
            &self.handles.markers,
        );
        self.lab.push_into(&mut self.scene, doc.rig());
    }

    /// The mesh's palette for the current pose (only what is drawn or framed needs it, not the
    /// picking in [`Self::input`]); cleared when the mesh is not shown.
    fn fill_palette(&mut self, doc: &Document) {
        match &doc.model {
            Some(m) if self.scene.options.view.shows_mesh() => {
                m.fill_palette(doc.world(), &mut self.scene.skin_palette);
            }
            _ => self.scene.skin_palette.clear(),
        }
    }

    /// The viewport's rectangle in the window (points), as of the last frame.
    #[must_use]
    pub fn rect(&self) -> egui::Rect {
        self.rect
    }

    /// Whether the view has once been laid out with its framing of the rig settled (the panels
    /// take a few frames to take their sizes when the window opens): until then its rectangle
    /// and camera are not yet what the user will see.
    #[must_use]
    pub fn has_settled(&self) -> bool {
        self.settled
    }

    /// What the pointer is over (as picked on the last frame), if anything.
    #[must_use]
    pub fn hovered_target(&self) -> Option<PickTarget> {
        self.hovered
    }

    /// What is under the window position `pos` (points), as the last frame drew it.
    #[must_use]
    pub fn pick_at(&self, pos: egui::Pos2) -> Option<PickTarget> {
        pick(&self.scene, self.ray_at(pos)).map(|h| h.target)
    }

    fn ray_at(&self, pos: egui::Pos2) -> crate::render::Ray {
        let local = pos - self.rect.min;
        self.camera.ray(Vec2::new(local.x, local.y), self.size())
    }

    /// Reads the pointer and keys over the viewport; returns the commands they mean.
    pub fn input(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        edit: &EditOptions,
    ) -> ViewportInput {
        let rect = ui.available_rect_before_wrap();
        self.rect = rect;
        if self.framing.settle > 0 {
            self.framing.settle -= 1;
            let settled = self.framing.settle;
            if rect != self.framing.framed_for && rect.width() > 1.0 && self.drag.is_none() {
                self.frame_rig(doc);
                self.framing.settle = settled;
            }
        }
        self.settled |= self.framing.settle == 0;
        let response = ui.interact(
            rect,
            ui.make_persistent_id("viewport"),
            egui::Sense::click_and_drag(),
        );
        let mut out = ViewportInput::default();
        self.fill_scene(doc);
        let pointer = response
            .hover_pos()
            .or_else(|| response.interact_pointer_pos());

        // hover (not while dragging: the dragged handle stays highlighted instead)
        if self.drag.is_none() {
            self.hovered =
                pointer.and_then(|p| pick(&self.scene, self.ray_at(p)).map(|h| h.target));
        }

        let keys = ui.input(|i| Keys {
            shift: i.modifiers.shift,
            ctrl: i.modifiers.command,
            scroll: i.smooth_scroll_delta.y,
            axis: key_axis(i),
            frame: i.key_pressed(egui::Key::F),
        });
        self.snapping = keys.ctrl && matches!(self.drag, Some(Drag::Goal { .. }));
        let typing = ui.ctx().egui_wants_keyboard_input();

        if response.drag_started() {
            let middle = response.dragged_by(egui::PointerButton::Middle);
            // pick where the button went down, not where the drag threshold was crossed
            let origin = ui.input(|i| i.pointer.press_origin()).or(pointer);
            self.drag = self.begin_drag(origin, middle, keys.shift, doc, edit, &mut out.commands);
        }

        if response.dragged() {
            let d = response.drag_delta();
            match self.drag {
                Some(Drag::Orbit) => {
                    self.camera.orbit(d.x, d.y);
                    out.animating = true;
                }
                Some(Drag::Pan) => {
                    self.camera
                        .pan(d.x, d.y, Vec2::new(rect.width(), rect.height()));
                    out.animating = true;
                }
                Some(Drag::Goal { .. }) => {
                    if let Some(p) = pointer {
                        self.drag_goal(p, keys, doc, edit, &mut out.commands);
                    }
                    out.dragging = true;
                }
                Some(Drag::Rotate { .. }) => {
                    if let Some(p) = pointer {
                        self.drag_rotate(p, keys.shift, doc, &mut out.commands);
                    }
                    out.dragging = true;
                }
                None => {}
            }
        }
        if response.drag_stopped() {
            self.drag = None;
        }

        if response.clicked() {
            let sel = self.clicked(pointer, doc);
            out.commands.push(Command::Select(sel));
        }

        if response.hovered() && keys.scroll != 0.0 && !matches!(self.drag, Some(Drag::Goal { .. }))
        {
            self.camera.zoom((keys.scroll * 0.0025).exp());
            out.animating = true;
        }
        if keys.frame && !typing {
            out.commands.push(Command::FrameCamera);
        }
        if out.dragging {
            out.animating = true;
        }
        out
    }

    /// What a drag starting at `origin` (window points) grabs: a goal (moved, or turned by a
    /// ring), else the camera (orbit, or pan with the middle button or Shift). Grabbing a goal
    /// selects it.
    fn begin_drag(
        &self,
        origin: Option<egui::Pos2>,
        middle: bool,
        shift: bool,
        doc: &Document,
        edit: &EditOptions,
        commands: &mut Vec<Command>,
    ) -> Option<Drag> {
        let hit = origin.and_then(|p| pick(&self.scene, self.ray_at(p)));
        match hit.map(|h| h.target) {
            Some(
                PickTarget::Goal(m)
                | PickTarget::GoalAxis { goal: m, .. }
                | PickTarget::GoalRing { goal: m, .. },
            ) if !middle && !shift && doc.goals[self.handles.goal_of[m]].pinned => {
                // a pinned goal holds still: select it, drag nothing
                commands.push(Command::Select(Selection::Goal(self.handles.goal_of[m])));
                None
            }
            Some(PickTarget::GoalRing { goal: m, axis }) if !middle => {
                let goal = self.handles.goal_of[m];
                let g = &doc.goals[goal];
                commands.push(Command::Select(Selection::Goal(goal)));
                let axis = match axis {
                    Some(a) => g.orientation.as_quat() * a.unit(),
                    None => self.camera.backward(),
                };
                let centre = v3(g.position);
                let start_angle = origin
                    .and_then(|p| ring_angle(self.ray_at(p), centre, axis))
                    .unwrap_or(0.0);
                Some(Drag::Rotate {
                    goal,
                    axis,
                    start: g.orientation,
                    start_angle,
                })
            }
            Some(PickTarget::Goal(m) | PickTarget::GoalAxis { goal: m, .. })
                if !middle && !shift =>
            {
                let goal = self.handles.goal_of[m];
                let axis = match hit.map(|h| h.target) {
                    Some(PickTarget::GoalAxis { axis, .. }) => Some(axis),
                    _ => None,
                };
                commands.push(Command::Select(Selection::Goal(goal)));
                let start = v3(doc.goals[goal].position);
                let chain_plane = if edit.plane_lock {
                    chain_plane(doc, goal)
                } else {
                    None
                };
                let (plane_point, normal) =
                    chain_plane.unwrap_or_else(|| self.free_plane(doc, goal, start, edit));
                let on_plane = origin
                    .and_then(|p| self.ray_at(p).hit_plane(plane_point, normal))
                    .unwrap_or(start);
                Some(Drag::Goal {
                    goal,
                    axis,
                    start,
                    plane_point,
                    plane_normal: normal,
                    grab: start - on_plane,
                    axis_grab: 0.0,
                    last_axis: None,
                    chain_plane,
                })
            }
            _ if middle || shift => Some(Drag::Pan),
            _ => Some(Drag::Orbit),
        }
    }

    /// The plane (a point and a normal) a goal sphere is dragged in, through `at`, as
    /// `edit.drag_plane` says (see [`DragPlane`]).
    fn free_plane(
        &self,
        doc: &Document,
        goal: usize,
        at: Vec3,
        edit: &EditOptions,
    ) -> (Vec3, Vec3) {
        let backward = self.camera.backward();
        let normal = match edit.drag_plane {
            DragPlane::View => backward,
            DragPlane::Ground => self.camera.up.vector(),
            DragPlane::Bone => {
                let m = doc.world()[doc.goals[goal].effector].matrix3;
                [m.x_axis, m.y_axis, m.z_axis]
                    .into_iter()
                    .map(|a| a.as_vec3().normalize_or_zero())
                    .max_by(|a, b| a.dot(backward).abs().total_cmp(&b.dot(backward).abs()))
                    .filter(|a| a.length_squared() > 0.5)
                    .unwrap_or(backward)
            }
        };
        // a plane seen edge-on cannot be dragged in: the view plane then
        let normal = if normal.dot(backward).abs() < 0.1 {
            backward
        } else {
            normal
        };
        (at, normal)
    }

    /// Moves the dragged goal after the pointer at `p`: in its plane, along an axis (an arrow
    /// or a held X / Y / Z), deeper with the wheel, onto the grid with Ctrl.
    fn drag_goal(
        &mut self,
        p: egui::Pos2,
        keys: Keys,
        doc: &Document,
        edit: &EditOptions,
        commands: &mut Vec<Command>,
    ) {
        let ray = self.ray_at(p);
        let world_per_pixel = self.camera.world_per_pixel(self.size().y);
        let free = match &self.drag {
            Some(Drag::Goal { goal, .. }) => {
                let at = v3(doc.goals[*goal].position);
                Some(self.free_plane(doc, *goal, at, edit))
            }
            _ => None,
        };
        let Some(Drag::Goal {
            goal,
            axis,
            start,
            plane_point,
            plane_normal,
            grab,
            axis_grab,
            last_axis,
            chain_plane,
        }) = &mut self.drag
        else {
            return;
        };
        let current = v3(doc.goals[*goal].position);
        let constraint = keys.axis.or(*axis);
        if constraint != *last_axis {
            // re-anchor at the goal's current place
            *start = current;
            let (pp, pn) = chain_plane.or(free).unwrap_or((current, Vec3::Z));
            *plane_point = pp;
            *plane_normal = pn;
            let on_plane = ray.hit_plane(pp, pn).unwrap_or(current);
            *grab = current - on_plane;
            if let Some(a) = constraint {
                *axis_grab = ray.closest_on_line(current, a.unit()).unwrap_or(0.0);
            }
            *last_axis = constraint;
        }
        // wheel while dragging: along the plane's normal (depth, for the view plane)
        if keys.scroll != 0.0 && constraint.is_none() && chain_plane.is_none() {
            *plane_point -= *plane_normal * keys.scroll * world_per_pixel;
        }
        let new = match constraint {
            Some(a) => ray
                .closest_on_line(*start, a.unit())
                .map(|s| *start + a.unit() * (s - *axis_grab)),
            None => ray
                .hit_plane(*plane_point, *plane_normal)
                .map(|h| h + *grab),
        };
        // Ctrl: onto the grid (in the chain's plane when there is one)
        let new = match (new, keys.ctrl) {
            (Some(p), true) => Some(snap_to_grid(
                p,
                edit.snap_step as f32,
                chain_plane.filter(|_| constraint.is_none()),
            )),
            (p, _) => p,
        };
        if let Some(new) = new.filter(|v| v.is_finite()) {
            if new != current {
                commands.push(Command::MoveGoal {
                    goal: *goal,
                    position: new.as_dvec3(),
                });
            }
        }
    }

    /// Turns the goal dragged by a ring after the pointer at `p` (in 15° steps with Shift).
    fn drag_rotate(&self, p: egui::Pos2, shift: bool, doc: &Document, commands: &mut Vec<Command>) {
        let Some(Drag::Rotate {
            goal,
            axis,
            start,
            start_angle,
        }) = self.drag
        else {
            return;
        };
        let centre = v3(doc.goals[goal].position);
        if let Some(a) = ring_angle(self.ray_at(p), centre, axis) {
            let mut turn = a - start_angle;
            if shift {
                turn = (turn / ROTATION_STEP).round() * ROTATION_STEP;
            }
            let q = glam::DQuat::from_axis_angle(axis.as_dvec3(), f64::from(turn)) * start;
            if q != doc.goals[goal].orientation {
                commands.push(Command::SetGoalOrientation {
                    goal,
                    orientation: q,
                });
            }
        }
    }

    /// What a click at `pointer` selects: a goal, a joint, a bone's joint, or nothing.
    fn clicked(&self, pointer: Option<egui::Pos2>, doc: &Document) -> Selection {
        let hit = pointer.and_then(|p| pick(&self.scene, self.ray_at(p)));
        match hit.map(|h| h.target) {
            Some(
                PickTarget::Goal(m)
                | PickTarget::GoalAxis { goal: m, .. }
                | PickTarget::GoalRing { goal: m, .. },
            ) => Selection::Goal(self.handles.goal_of[m]),
            Some(PickTarget::Joint(j)) => Selection::Joint(j),
            // a bone hanging from a fixed helper node (a root, an armature) selects the
            // joint it leads to
            Some(PickTarget::Bone { parent, child }) => {
                if doc.rig().dof_range(parent).is_empty() {
                    Selection::Joint(child)
                } else {
                    Selection::Joint(parent)
                }
            }
            None => Selection::None,
        }
    }

    /// Draws the scene (after the frame's IK step) into the rect [`Self::input`] reserved.
    pub fn paint(&mut self, ui: &mut egui::Ui, doc: &Document, input: &ViewportInput) {
        let rect = self.rect;
        self.fill_scene(doc);
        self.fill_palette(doc);
        let painter = ui.painter_at(rect);
        let ppp = ui.ctx().pixels_per_point();
        self.render_scene(&painter, rect, ppp, doc);
        self.paint_texts(&painter, doc, input, rect);
    }

    /// Renders the scene into the viewport's texture and shows it in `rect` (uploading a new
    /// mesh model first), or says there is no GPU renderer.
    fn render_scene(
        &mut self,
        painter: &egui::Painter,
        rect: egui::Rect,
        ppp: f32,
        doc: &Document,
    ) {
        if let Some(gpu) = &mut self.gpu {
            let size = [
                (rect.width() * ppp).round().max(1.0) as u32,
                (rect.height() * ppp).round().max(1.0) as u32,
            ];
            let device = &gpu.state.device;
            if gpu.target.resize(device, size) {
                gpu.state
                    .renderer
                    .write()
                    .update_egui_texture_from_wgpu_texture(
                        device,
                        gpu.target.colour_view(),
                        wgpu::FilterMode::Linear,
                        gpu.texture,
                    );
            }
            // upload a new model once (inside an error scope: a model the GPU cannot hold must
            // not take the app down); a refused one is not tried again
            let wanted = doc.model.as_ref().map(|m| m.id);
            if gpu.renderer.model_id() != wanted && self.refused_model != wanted {
                let queue = &gpu.state.queue;
                let renderer = &mut gpu.renderer;
                let result = crate::render::offscreen::scoped(device, || {
                    renderer.set_model(device, queue, doc.model.as_deref())
                });
                let failure = match result {
                    Ok(Ok(())) => None,
                    Ok(Err(e)) => Some(e),
                    Err(e) => Some(e.to_string()),
                };
                if let Some(e) = failure {
                    log::warn!("{}: the mesh is not drawn: {e}", doc.name);
                    self.mesh_error = Some(format!("the mesh is not drawn: {e}"));
                    self.refused_model = wanted;
                    let _ = gpu.renderer.set_model(device, queue, None);
                } else {
                    self.mesh_error = None;
                }
            }
            gpu.renderer.prepare(
                device,
                &gpu.state.queue,
                &self.scene,
                &self.camera,
                gpu.target.size(),
            );
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("ik viewport"),
            });
            gpu.renderer.render_to_target(&mut encoder, &gpu.target);
            gpu.state.queue.submit([encoder.finish()]);
            painter.image(
                gpu.texture,
                rect,
                egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                egui::Color32::WHITE,
            );
        } else {
            painter.rect_filled(rect, 0.0, egui::Color32::from_gray(40));
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "no GPU renderer available",
                egui::FontId::proportional(16.0),
                egui::Color32::GRAY,
            );
        }
    }

    /// The hints, the lab's note and what the pointer is over.
    fn paint_texts(
        &self,
        painter: &egui::Painter,
        doc: &Document,
        input: &ViewportInput,
        rect: egui::Rect,
    ) {
        // hints and the hovered item
        let hint = if input.dragging {
            "drag: in the Goals panel's plane | X / Y / Z or an arrow: along that axis | wheel: across the plane"
        } else {
            "left-drag: orbit | Shift/middle-drag: pan | wheel: zoom | F: frame | drag a goal to move it"
        };
        painter.text(
            rect.left_bottom() + egui::vec2(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            hint,
            egui::FontId::proportional(12.0),
            egui::Color32::from_gray(170),
        );
        let hovered = self.hovered.map(|t| match t {
            PickTarget::GoalRing { goal: m, axis } => {
                let g = &doc.goals[self.handles.goal_of[m]];
                let about = axis.map_or("the view", Axis::name);
                format!(
                    "turn the goal of {} about {about} (Shift: 15° steps)",
                    doc.rig().joint(g.effector).name
                )
            }
            PickTarget::Goal(m) | PickTarget::GoalAxis { goal: m, .. } => {
                let g = &doc.goals[self.handles.goal_of[m]];
                let marked = self
                    .handles
                    .unreachable
                    .get(self.handles.goal_of[m])
                    .copied()
                    .unwrap_or(false);
                let state = if marked { " (unreachable)" } else { "" };
                format!("goal: {}{state}", doc.rig().joint(g.effector).name)
            }
            PickTarget::Joint(j) | PickTarget::Bone { parent: j, .. } => {
                let joint = doc.rig().joint(j);
                format!("{} ({})", joint.name, joint.kind.name())
            }
        });
        if let Some(note) = &self.lab.note {
            // right-aligned in the top-right corner, wrapped to half the view
            let wrap = (0.5 * rect.width()).max(120.0);
            let galley = painter.layout(
                note.clone(),
                egui::FontId::proportional(13.0),
                egui::Color32::from_gray(200),
                wrap,
            );
            let pos = rect.right_top() + egui::vec2(-8.0 - galley.size().x, 8.0);
            painter.galley(pos, galley, egui::Color32::from_gray(200));
        }
        if let Some(text) = hovered {
            painter.text(
                rect.left_top() + egui::vec2(8.0, 8.0),
                egui::Align2::LEFT_TOP,
                text,
                egui::FontId::proportional(14.0),
                egui::Color32::WHITE,
            );
        }
    }
}
