// DemSystem::save / load: the binary dump of the dynamic state inside the explicit route's
// checkpoint (relax/explicit/checkpoint.hpp): counters, per-sphere arrays, the CSR pair list with its
// histories and per-pair outputs, the wall histories. load() checks the sizes, dt, the radii and the
// pair list against this system (InputError on a mismatch), then rebuilds the derived data.
#include <cstring>
#include <istream>
#include <ostream>
#include <string>

#include "explicit/dem.hpp"
#include "io/binary_io.hpp"

namespace packrelax::dem {

using contact::ContactHistory;

namespace {
constexpr char kMagic[8] = {'P', 'R', 'X', 'D', 'E', 'M', '0', '3'};  // format 03: CSR pair list, wall histories

using binary::get;
using binary::get_vec;
using binary::put;
using binary::put_vec;
}  // namespace

void DemSystem::save(std::ostream& o) const {
  o.write(kMagic, sizeof kMagic);
  put(o, static_cast<std::uint64_t>(n_));
  put(o, static_cast<std::uint64_t>(nm_));
  put(o, dt_);
  put(o, steps_);
  put(o, rebuilds_);
  put_vec(o, rad_);
  put_vec(o, x_);
  put_vec(o, x0_);
  put_vec(o, xbuild_);
  put_vec(o, v_);
  put_vec(o, w_);
  put_vec(o, f_);
  put_vec(o, t_);
  put_vec(o, row_);
  std::vector<std::uint32_t> pj(pairs_.size());
  std::vector<Vec3> spring(pairs_.size());
  std::vector<std::uint8_t> state(pairs_.size());
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    pj[p] = pairs_[p].j;
    spring[p] = pairs_[p].spring;
    state[p] = static_cast<std::uint8_t>(pairs_[p].state());
  }
  put_vec(o, pj);
  put_vec(o, spring);
  put_vec(o, state);
  put_vec(o, out_);  // in pair order
  std::vector<Vec3> wspring(wall_hist_.size());
  std::vector<std::uint8_t> wslide(wall_hist_.size());
  for (std::size_t q = 0; q < wall_hist_.size(); ++q) {
    wspring[q] = wall_hist_[q].spring;
    wslide[q] = wall_hist_[q].sliding ? 1 : 0;
  }
  put_vec(o, wspring);
  put_vec(o, wslide);
  if (!o) throw InputError("checkpoint: write failed");
}

void DemSystem::load(std::istream& in) {
  char magic[8];
  in.read(magic, sizeof magic);
  if (!in || std::memcmp(magic, kMagic, sizeof magic) != 0) throw InputError("checkpoint: not a packrelax DEM checkpoint");
  std::uint64_t n = 0, nm = 0;
  get(in, n);
  get(in, nm);
  if (n != n_ || nm != nm_)
    throw InputError("checkpoint: it holds " + std::to_string(n) + " spheres (" + std::to_string(nm) + " mobile), this run has " +
                     std::to_string(n_) + " (" + std::to_string(nm_) + ")");
  double dt = 0;
  get(in, dt);
  if (dt != dt_) throw InputError("checkpoint: time step " + std::to_string(dt) + " s differs from this run's " + std::to_string(dt_));
  get(in, steps_);
  get(in, rebuilds_);
  std::vector<double> rad;
  get_vec(in, rad, n_);
  if (rad != rad_) throw InputError("checkpoint: sphere radii differ from this run's");
  const std::uint64_t big = std::uint64_t(1) << 40;
  get_vec(in, x_, n_);
  get_vec(in, x0_, n_);
  get_vec(in, xbuild_, n_);
  get_vec(in, v_, n_);
  get_vec(in, w_, n_);
  get_vec(in, f_, n_);
  get_vec(in, t_, n_);
  std::vector<std::uint32_t> row, pj;
  std::vector<Vec3> spring;
  std::vector<std::uint8_t> state;
  get_vec(in, row, n_ + 1);
  get_vec(in, pj, big);
  get_vec(in, spring, big);
  get_vec(in, state, big);
  std::vector<PairOut> out;  // in pair order
  get_vec(in, out, big);
  std::vector<Vec3> wspring;
  std::vector<std::uint8_t> wslide;
  get_vec(in, wspring, big);
  get_vec(in, wslide, big);
  if (wspring.size() != wall_hist_.size() || wslide.size() != wall_hist_.size())
    throw InputError("checkpoint: it has " + std::to_string(wspring.size()) + " wall histories, this run " +
                     std::to_string(wall_hist_.size()) + " (different walls?)");
  for (std::size_t q = 0; q < wall_hist_.size(); ++q) wall_hist_[q] = ContactHistory{wspring[q], wslide[q] != 0};
  const std::size_t np = pj.size();
  if (x_.size() != n_ || row.size() != nm_ + 1 || spring.size() != np || state.size() != np || out.size() != np ||
      row.front() != 0 || row.back() != np)
    throw InputError("checkpoint: inconsistent arrays");
  for (std::size_t i = 0; i < nm_; ++i) {
    if (row[i] > row[i + 1]) throw InputError("checkpoint: corrupt pair list");
    for (std::uint32_t p = row[i]; p < row[i + 1]; ++p)
      if (pj[p] >= n_ || pj[p] <= i || (p > row[i] && pj[p] <= pj[p - 1]) || state[p] > static_cast<std::uint8_t>(PairState::Slip))
        throw InputError("checkpoint: corrupt pair list");
  }
  // Rebuild the derived data (parameter indices, j-gathers) for the loaded list.
  row_ = std::move(row);
  pairs_.resize(np);
  for (std::size_t i = 0; i < nm_; ++i)
    for (std::uint32_t p = row_[i]; p < row_[i + 1]; ++p) {
      pairs_[p] = PairRec{spring[p], pj[p], param_index(static_cast<std::uint32_t>(i), pj[p]) << 2};
      pairs_[p].set_state(static_cast<PairState>(state[p]));
    }
  build_derived();
  out_ = std::move(out);
  time_ = static_cast<double>(steps_) * dt_;
  events_ = StepEvents{};
}

}  // namespace packrelax::dem
