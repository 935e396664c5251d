#include "render/stencil_pipeline.h"

#include <algorithm>
#include <utility>

#include <glm/mat4x4.hpp>

#include "render/cpu_raster.h"
#include "render/shading_pass.h"

namespace wallsync::render {
namespace {

constexpr std::size_t kMaxPendingRecords = 8192;  // nobody collecting: keep memory bounded

ShadowLight to_shadow_light(const Light& l) {
  return l.kind == config::LightKind::kDirectional
             ? ShadowLight::directional(glm::dvec3(l.direction))
             : ShadowLight::point(glm::dvec3(l.position));
}

// Grown by a hair: a flat caster (a ground plane) has a degenerate box, which
// the separation tests may call disjoint from everything; a larger box only
// makes the decisions more conservative.
CasterBounds padded_bounds(const Mesh& mesh, const glm::dmat4& model) {
  CasterBounds b = world_bounds(mesh, model);
  const double pad =
      1e-4 * glm::length(b.hi - b.lo) + 1e-9 * (glm::length(b.hi) + glm::length(b.lo)) + 1e-12;
  b.lo -= glm::dvec3(pad);
  b.hi += glm::dvec3(pad);
  return b;
}

int eye_index(const ViewState& view) {
  return view.setup.eye == config::Eye::kRight ? 1 : 0;
}

ScissorRect unite(const ScissorRect& a, const ScissorRect& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  const int x0 = std::min(a.x, b.x), y0 = std::min(a.y, b.y);
  const int x1 = std::max(a.x + a.width, b.x + b.width),
            y1 = std::max(a.y + a.height, b.y + b.height);
  return {x0, y0, x1 - x0, y1 - y0};
}

ScissorRect whole_view(const ViewState& view) {
  const glm::ivec4 vp = view.setup.viewport;
  return {vp.x, vp.y, vp.z, vp.w};
}

}  // namespace

std::vector<std::uint8_t> StencilCapture::shadow_mask() const {
  std::vector<std::uint8_t> out(stencil.size());
  for (std::size_t i = 0; i < stencil.size(); ++i) out[i] = (stencil[i] & count_mask) != 0 ? 1 : 0;
  return out;
}

Result<std::unique_ptr<StencilPipeline>> StencilPipeline::create(const Scene& scene,
                                                                 const StencilOptions& options) {
  std::unique_ptr<StencilPipeline> p(new StencilPipeline());
  p->options_ = options;
  p->scene_ = &scene;
  Result<LitProgram> lit = LitProgram::create();
  if (!lit) return lit.error();
  p->lit_ = std::move(lit).value();
  Result<VolumeProgram> volume = VolumeProgram::create();
  if (!volume) return volume.error();
  p->volume_program_ = std::move(volume).value();
  Result<MirrorPass> mirrors = MirrorPass::create();
  if (!mirrors) return mirrors.error();
  p->mirrors_ = std::make_unique<MirrorPass>(std::move(mirrors).value());

  // Topology once, at load: which meshes may have volumes.
  std::vector<std::uint8_t> closed;
  for (const Mesh& mesh : scene.meshes) {
    Result<MeshTopology> topo = build_topology(mesh);
    if (!topo) {
      p->topologies_.emplace_back();
      p->mesh_problems_.push_back(topo.error().message);
      closed.push_back(0);
      continue;
    }
    const ManifoldCheck check = check_closed_manifold(*topo);
    std::string problem;
    if (!check.closed)
      problem = "mesh '" + mesh.name + "': " + check.message;
    else if (mesh.alpha_tested)
      problem = "mesh '" + mesh.name + "': alpha-tested";
    p->mesh_problems_.push_back(problem);
    closed.push_back(problem.empty() ? 1 : 0);
    p->topologies_.push_back(std::move(topo).value());
  }
  for (const MeshInstance& inst : scene.instances) {
    CasterPath path = CasterPath::kNone;
    if (inst.casts_shadows && inst.mesh < scene.meshes.size() &&
        !scene.meshes[inst.mesh].indices.empty())
      path = closed[inst.mesh] ? CasterPath::kVolume : CasterPath::kShadowMap;
    // A mesh whose indices are invalid cannot be drawn into a map either.
    if (path == CasterPath::kShadowMap && p->topologies_[inst.mesh].triangles.empty())
      path = CasterPath::kNone;
    p->paths_.push_back(path);
  }
  p->lights_.resize(scene.lights.size());
  for (LightFrame& lf : p->lights_) {
    Result<ShadowMap> map = ShadowMap::create(options.shadow_map_size);
    if (!map) return map.error();
    lf.map = std::move(map).value();
  }
  return Result<std::unique_ptr<StencilPipeline>>(std::move(p));
}

StencilPipeline::~StencilPipeline() {
  if (!query_pool_.empty())
    glDeleteQueries(static_cast<GLsizei>(query_pool_.size()), query_pool_.data());
}

void StencilPipeline::prepare(const FrameState& frame) {
  if (have_frame_ && frame.scene_time_s == frame_time_s_ && frame.models == frame_models_) return;
  have_frame_ = true;
  frame_time_s_ = frame.scene_time_s;
  frame_models_ = frame.models;
  if (pending_.size() > kMaxPendingRecords) take_records();
  const Scene& scene = *frame.scene;
  for (std::size_t li = 0; li < lights_.size(); ++li) {
    LightFrame& lf = lights_[li];
    const Light& light = scene.lights[li];
    // A dark light's shadows darken nothing: no volumes, no map.
    lf.casts = light.casts_shadows && light_on(li);
    lf.light = to_shadow_light(light);
    lf.volume_bounds.clear();
    lf.map_casters.clear();
    lf.map_bounds.clear();
    lf.map_ready = false;
    std::vector<ShadowVolume> volumes;
    if (lf.casts) {
      for (std::size_t i = 0; i < scene.instances.size(); ++i) {
        const Mesh& mesh = scene.meshes[scene.instances[i].mesh];
        const glm::dmat4 model(frame.models[i]);
        if (paths_[i] == CasterPath::kVolume) {
          volumes.push_back(
              build_shadow_volume(topologies_[scene.instances[i].mesh], model, lf.light));
          lf.volume_bounds.push_back(padded_bounds(mesh, model));
        } else if (paths_[i] == CasterPath::kShadowMap) {
          lf.map_casters.push_back(i);
          lf.map_bounds.push_back(padded_bounds(mesh, model));
        }
      }
    }
    lf.volumes.upload(volumes);
  }
}

bool StencilPipeline::volume_needed(const PassContext& ctx, std::size_t light) {
  prepare(ctx.frame);
  const LightFrame& lf = lights_[light];
  if (options_.force_all_passes) return true;
  if (!lf.casts || lf.volume_bounds.empty()) return false;
  return shadows_may_touch_frustum(glm::dmat4(ctx.view.setup.view),
                                   glm::dmat4(ctx.view.setup.projection), lf.light,
                                   lf.volume_bounds);
}

bool StencilPipeline::map_needed(const PassContext& ctx, std::size_t light) {
  prepare(ctx.frame);
  const LightFrame& lf = lights_[light];
  if (options_.force_all_passes) return true;
  if (!lf.casts || lf.map_casters.empty()) return false;
  return shadows_may_touch_frustum(glm::dmat4(ctx.view.setup.view),
                                   glm::dmat4(ctx.view.setup.projection), lf.light, lf.map_bounds);
}

bool StencilPipeline::light_on(std::size_t light) const {
  return options_.force_all_passes || !light_is_dark(scene_->lights[light]);
}

bool StencilPipeline::reflects(const PassContext& ctx) const {
  return ctx.frame.scene->mirror_depth > 0 && ctx.view.mirrors_facing > 0;
}

bool StencilPipeline::mirrors_needed(const PassContext& ctx) const {
  if (options_.force_all_passes) return true;
  if (ctx.view.mirrors_visible == 0) return false;
  // Without reflections the pass draws every visible mirror, backs included,
  // as a plain surface; with them it draws only mirrors seen from the front.
  return ctx.frame.scene->mirror_depth <= 0 || ctx.view.mirrors_facing > 0;
}

bool StencilPipeline::mirror_backs_needed(const PassContext& ctx) const {
  if (options_.force_all_passes) return true;
  // Without reflections the mirrors pass draws the backs itself.
  return ctx.frame.scene->mirror_depth > 0 && ctx.view.mirrors_visible > ctx.view.mirrors_facing;
}

GLuint StencilPipeline::next_query() {
  if (!options_.count_samples) return 0;
  if (queries_used_ == query_pool_.size()) {
    GLuint q = 0;
    glGenQueries(1, &q);
    query_pool_.push_back(q);
  }
  return query_pool_[queries_used_++];
}

void StencilPipeline::run_ambient(const PassContext& ctx) {
  prepare(ctx.frame);
  dirty_ = {};
  view_volume_ran_.assign(lights_.size(), 0);
  view_map_used_.assign(lights_.size(), 0);
  view_record_.assign(lights_.size(), kNoRecord);
  draw_ambient(ctx, lit_, Reflection{}, StencilGate{});
}

void StencilPipeline::run_shadow_map(const PassContext& ctx, std::size_t light) {
  prepare(ctx.frame);
  LightFrame& lf = lights_[light];
  if (lf.map_casters.empty()) return;
  if (!lf.map_ready) {  // once per frame, whichever view needs it first
    lf.map.render(ctx.frame, ctx.gpu, ctx.frame.scene->lights[light], lf.map_casters,
                  lf.map_bounds);
    lf.map_ready = true;
  }
  if (light < view_map_used_.size()) view_map_used_[light] = 1;
}

std::size_t StencilPipeline::record_for(const PassContext& ctx, std::size_t light, int level) {
  if (level == 0 && light < view_record_.size() && view_record_[light] != kNoRecord)
    return view_record_[light];
  PendingRecord r;
  r.record.view = ctx.view.setup.name;
  r.record.eye = eye_index(ctx.view);
  r.record.light = light;
  r.record.mirror_level = level;
  pending_.push_back(std::move(r));
  if (level == 0 && light < view_record_.size()) view_record_[light] = pending_.size() - 1;
  return pending_.size() - 1;
}

void StencilPipeline::run_volume(const PassContext& ctx, std::size_t light,
                                 const Reflection& reflection) {
  prepare(ctx.frame);
  const LightFrame& lf = lights_[light];
  VolumePassDesc desc;
  const bool mirrored = reflection.level > 0;
  if (mirrored || options_.volume_method == VolumeChoice::kZFail) {
    desc.method = VolumeMethod::kZFail;  // the eye's place among reflected volumes is not analysed
  } else if (options_.volume_method == VolumeChoice::kZPass) {
    desc.method = VolumeMethod::kZPass;
  } else {
    const auto corners =
        near_plane_corners(glm::dmat4(ctx.view.setup.view), glm::dmat4(ctx.view.setup.projection));
    desc.method = z_pass_safe(corners, lf.light, lf.volume_bounds) ? VolumeMethod::kZPass
                                                                   : VolumeMethod::kZFail;
  }
  desc.count_mask = (mirrored || reflects(ctx)) ? kMirrorCountMask : 0xFFu;
  if (mirrored) {
    desc.scissor = whole_view(ctx.view);
    desc.gate = {true, static_cast<std::uint32_t>(reflection.level) << kMirrorLevelShift,
                 kMirrorLevelMask};
  } else {
    const ScissorRect bounds = lf.volume_bounds.empty()
                                   ? ScissorRect{}
                                   : volume_scissor(ctx.view, lf.light, lf.volume_bounds);
    desc.scissor = unite(dirty_, bounds);
    dirty_ = bounds;
  }
  desc.samples_query = next_query();
  Reflection volumes_reflection = reflection;
  volumes_reflection.clip_plane = glm::vec4(0.0f);  // clipping would open the closed volumes
  const bool drew = run_volume_pass(ctx, volume_program_, lf.volumes, volumes_reflection, desc);
  const std::size_t r = record_for(ctx, light, reflection.level);
  pending_[r].record.volume_pass = true;
  pending_[r].record.method = desc.method;
  pending_[r].volume_query = drew ? desc.samples_query : 0;
  if (!drew && desc.samples_query != 0) --queries_used_;  // unused: give it back
  if (!mirrored && light < view_volume_ran_.size()) view_volume_ran_[light] = 1;
  if (options_.capture) capture(ctx, light, reflection, desc.method, desc.count_mask);
}

void StencilPipeline::run_lit(const PassContext& ctx, std::size_t light,
                              const Reflection& reflection, bool volume_ran) {
  const LightFrame& lf = lights_[light];
  StencilGate gate;
  const bool mirrored = reflection.level > 0;
  const std::uint32_t level_ref = static_cast<std::uint32_t>(reflection.level) << kMirrorLevelShift;
  if (mirrored)
    gate = {true, level_ref, volume_ran ? 0xFFu : kMirrorLevelMask};
  else if (volume_ran)
    gate = {true, 0, reflects(ctx) ? kMirrorCountMask : 0xFFu};
  ShadowMapBinding map;
  const bool map_used =
      mirrored ? lf.map_ready : (light < view_map_used_.size() && view_map_used_[light]);
  if (map_used) map = lf.map.binding();
  const GLuint query = next_query();
  if (query != 0) glBeginQuery(GL_SAMPLES_PASSED, query);
  draw_lit(ctx, lit_, reflection, light, gate, map);
  if (query != 0) glEndQuery(GL_SAMPLES_PASSED);
  pending_[record_for(ctx, light, reflection.level)].lit_query = query;
}

void StencilPipeline::draw_reflected(const PassContext& ctx, const Reflection& reflection) {
  const StencilGate level_gate{
      true, static_cast<std::uint32_t>(reflection.level) << kMirrorLevelShift, kMirrorLevelMask};
  draw_ambient(ctx, lit_, reflection, level_gate);
  for (std::size_t i = 0; i < lights_.size(); ++i) {
    if (!light_on(i)) continue;
    LightFrame& lf = lights_[i];
    if (lf.casts && !lf.map_casters.empty() && !lf.map_ready) {
      lf.map.render(ctx.frame, ctx.gpu, ctx.frame.scene->lights[i], lf.map_casters, lf.map_bounds);
      lf.map_ready = true;
    }
    const bool volumes = lf.casts && !lf.volume_bounds.empty();
    if (volumes) run_volume(ctx, i, reflection);
    run_lit(ctx, i, reflection, volumes);
  }
  dirty_ = whole_view(ctx.view);
}

void StencilPipeline::capture(const PassContext& ctx, std::size_t light,
                              const Reflection& reflection, VolumeMethod method,
                              std::uint32_t count_mask) {
  const glm::ivec4 vp = ctx.view.setup.viewport;
  StencilCapture c;
  c.view = ctx.view.setup.name;
  c.eye = eye_index(ctx.view);
  c.light = light;
  c.mirror_level = reflection.level;
  c.method = method;
  c.count_mask = count_mask;
  c.width = vp.z;
  c.height = vp.w;
  const auto n = static_cast<std::size_t>(vp.z) * static_cast<std::size_t>(vp.w);
  std::vector<std::uint32_t> packed(n);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, ctx.target.fbo());
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(vp.x, vp.y, vp.z, vp.w, GL_DEPTH_STENCIL, GL_UNSIGNED_INT_24_8, packed.data());
  packed = flip_rows(packed, vp.z, vp.w);
  c.depth.resize(n);
  c.stencil.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    c.depth[i] = static_cast<float>(static_cast<double>(packed[i] >> 8) / 16777215.0);
    c.stencil[i] = static_cast<std::uint8_t>(packed[i] & 0xFFu);
  }
  if (ctx.target.has_ids()) {
    std::vector<std::uint32_t> ids(n);
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    glReadPixels(vp.x, vp.y, vp.z, vp.w, GL_RED_INTEGER, GL_UNSIGNED_INT, ids.data());
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    c.ids = flip_rows(ids, vp.z, vp.w);
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  captures_.push_back(std::move(c));
}

std::vector<LightPassRecord> StencilPipeline::take_records() {
  std::vector<LightPassRecord> out;
  out.reserve(pending_.size());
  for (PendingRecord& p : pending_) {
    GLuint64 n = 0;
    if (p.volume_query != 0) {
      glGetQueryObjectui64v(p.volume_query, GL_QUERY_RESULT, &n);
      p.record.volume_samples = n;
    }
    if (p.lit_query != 0) {
      glGetQueryObjectui64v(p.lit_query, GL_QUERY_RESULT, &n);
      p.record.lit_samples = n;
    }
    out.push_back(std::move(p.record));
  }
  pending_.clear();
  view_record_.assign(view_record_.size(), kNoRecord);
  queries_used_ = 0;
  return out;
}

std::vector<StencilCapture> StencilPipeline::take_captures() {
  std::vector<StencilCapture> out;
  out.swap(captures_);
  return out;
}

PassGraph StencilPipeline::graph() {
  PassGraph g;
  g.add({"clear", 0, kColor | kDepth | kStencil | kIds, {}, run_clear_pass});
  g.add({"ambient", kDepth, kColor | kDepth | kIds, {}, [this](const PassContext& ctx) {
           run_ambient(ctx);
         }});
  for (std::size_t i = 0; i < scene_->lights.size(); ++i) {
    const std::string n = std::to_string(i);
    g.add({"shadow_map." + n, 0, kShadowMaps,
           [this, i](const PassContext& ctx) { return map_needed(ctx, i); },
           [this, i](const PassContext& ctx) { run_shadow_map(ctx, i); }});
    g.add({"shadow_volume." + n, kDepth | kStencil, kStencil,
           [this, i](const PassContext& ctx) { return volume_needed(ctx, i); },
           [this, i](const PassContext& ctx) { run_volume(ctx, i, Reflection{}); }});
    g.add({"lit." + n,
           kColor | kDepth | kStencil | kShadowMaps,
           kColor,
           [this, i](const PassContext&) { return light_on(i); },
           [this, i](const PassContext& ctx) {
             run_lit(ctx, i, Reflection{}, i < view_volume_ran_.size() && view_volume_ran_[i] != 0);
           }});
  }
  // Before the mirrors pass, so a back in front of a reflecting front hides it
  // (the mark there tests depth). Its own pass, so a view that sees only
  // backs still leaves the mirrors pass (and its stencil levels) out.
  g.add({"mirror_backs", kDepth, kColor | kDepth | kIds,
         [this](const PassContext& ctx) { return mirror_backs_needed(ctx); },
         [](const PassContext& ctx) {
           if (ctx.frame.scene->mirror_depth > 0) run_mirror_back_pass(ctx);
         }});
  g.add({"mirrors", kColor | kDepth | kStencil | kShadowMaps, kColor | kDepth | kStencil | kIds,
         [this](const PassContext& ctx) { return mirrors_needed(ctx); },
         [this](const PassContext& ctx) {
           if (ctx.frame.scene->mirror_depth <= 0) {
             run_mirror_surface_pass(ctx);  // no reflections configured: plain surfaces
             return;
           }
           mirrors_->run(
               ctx, [this](const PassContext& c, const Reflection& r) { draw_reflected(c, r); },
               options_.force_all_passes);
         }});
  return g;
}

}  // namespace wallsync::render
