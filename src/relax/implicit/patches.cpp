#include "relax/implicit/patches.hpp"

#include <algorithm>
#include <cstdio>
#include <iterator>
#include <ostream>

#include "relax/implicit/implicit.hpp"

namespace packrelax::implicit::detail {

PatchStage::PatchStage(SolveContext& ctx, const Material& material)
    : ctx_(ctx),
      material_(material),
      rounds_left_(ctx.opt.patches.fraction > 0 && ctx.bed.scales.pp.mu > 0 ? ctx.opt.patches.rounds : 0) {}

bool PatchStage::round_available() { return rounds_left_ > 0 && !ctx_.out_of_time(); }

std::optional<PatchStage::Selection> PatchStage::select() {
  BedState& bed = ctx_.bed;
  const ImplicitOptions& opt = ctx_.opt;
  const std::size_t n = bed.n;
  bed.rebuild_pairs();
  const ForceEvaluation sf = bed.forces(1.0);
  Selection sel;
  sel.r_before = sf.ratio();
  sel.threshold = std::max(opt.target_force_ratio, opt.patches.fraction * sel.r_before);
  std::vector<char> seed(n, 0);
  sel.selected.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (bed.inactive(i)) continue;
    if (bed.sphere_ratio(sf, i) > sel.threshold) {
      seed[i] = sel.selected[i] = 1;
      ++sel.seeds;
    }
  }
  if (sel.seeds == 0) return std::nullopt;
  for (const auto& pr : find_pairs_within(bed.centres, opt.patches.radius * bed.scales.d)) {
    if (seed[pr.i] && !bed.inactive(pr.j)) sel.selected[pr.j] = 1;
    if (seed[pr.j] && !bed.inactive(pr.i)) sel.selected[pr.i] = 1;
  }
  std::size_t nactive = 0;
  for (std::size_t i = 0; i < n; ++i) {
    nactive += !bed.inactive(i);
    sel.mobile += sel.selected[i];
  }
  if (2 * sel.mobile > nactive) return std::nullopt;
  return sel;
}

PatchStage::Outcome PatchStage::relax(const Selection& sel) {
  BedState& bed = ctx_.bed;
  const ImplicitOptions& opt = ctx_.opt;
  ImplicitSummary& S = ctx_.summary;
  const auto t_patch = Clock::now();
  --rounds_left_;
  Packing sub = bed.packing;
  for (std::size_t i = 0; i < bed.n; ++i) {
    sub.centres[i] = bed.centres[i] + bed.centroid;
    sub.mobility[i] = sel.selected[i] ? Mobility::Mobile : Mobility::Fixed;
  }
  ImplicitOptions so = opt;
  so.patches.fraction = 0;
  so.friction_stage = FrictionStage::Off;
  so.progress = nullptr;
  so.on_progress = nullptr;
  if (opt.max_wall_seconds > 0) so.max_wall_seconds = std::max(1e-3, opt.max_wall_seconds - ctx_.elapsed());
  TangentialHistory h;
  h.springs = bed.history;
  const BedSnapshot before = ctx_.snapshot_for_ceiling();
  const ImplicitResult pr = relax_implicit(sub, material_, so, &h);
  // Adopt the patch: its spheres' positions, and the springs of every pair touching them (a pair
  // that the patch opened has none); the rest of the history is unchanged.
  const auto& selected = sel.selected;
  for (std::size_t i = 0; i < bed.n; ++i)
    if (selected[i]) bed.centres[i] = pr.state.positions[i] - bed.centroid;
  for (auto it = bed.history.begin(); it != bed.history.end();)
    it = selected[it->first.first] || selected[it->first.second] ? bed.history.erase(it) : std::next(it);
  for (const auto& [key, sp] : pr.history.springs)
    if (selected[key.first] || selected[key.second]) bed.history[key] = sp;
  bed.restart_step_here();
  bed.rebuild_pairs();
  Outcome out;
  const double r_after = bed.forces(1.0).ratio();
  if (ctx_.undo_above_ceiling(before, r_after)) {  // the patch left the bed above the ceiling: no more rounds
    rounds_left_ = 0;
    out.reverted = true;
  }
  ++S.patch_rounds;
  S.patch_spheres += static_cast<int>(sel.mobile);
  out.nested_stop = pr.summary.stop_reason;
  out.nested_ratio = pr.summary.max_force_ratio;
  out.nested_outer_iterations = pr.summary.outer_iterations;
  out.seconds = since(t_patch);
  S.seconds_patches += out.seconds;
  if (opt.progress) {
    char line[256];
    std::snprintf(line, sizeof line,
                  "implicit: patch %d: %zu spheres above %.1e, %zu mobile in the patch: %s at %.3e; whole bed %.3e -> %.3e%s | %.2f s\n",
                  S.patch_rounds, sel.seeds, sel.threshold, sel.mobile, to_string(pr.summary.stop_reason), pr.summary.max_force_ratio,
                  sel.r_before, r_after, out.reverted ? " (above the ceiling: reverted)" : "", ctx_.elapsed());
    *opt.progress << line << std::flush;
  }
  return out;
}

}  // namespace packrelax::implicit::detail
