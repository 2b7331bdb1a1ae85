#include "analysis/fits.hpp"

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>
#include <numbers>
#include <Eigen/LU>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>

#include "model/types.hpp"

namespace packrelax::analysis {

const char* to_string(FitStatus s) {
  switch (s) {
    case FitStatus::NotAttempted: return "not_attempted";
    case FitStatus::Converged: return "converged";
    case FitStatus::NotConverged: return "not_converged";
    case FitStatus::Failed: return "failed";
  }
  return "?";
}

namespace {

// Adapter in the shape Eigen's NumericalDiff / LevenbergMarquardt expect.
struct LmFunctor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  const ResidualFunction* f = nullptr;
  int n_in = 0, n_out = 0;
  int inputs() const { return n_in; }
  int values() const { return n_out; }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& fvec) const {
    fvec.resize(n_out);
    (*f)(x, fvec);
    return fvec.allFinite() ? 0 : -1;  // a negative return makes MINPACK stop (UserAsked)
  }
};

}  // namespace

LmResult levenberg_marquardt(const ResidualFunction& f, int n_residuals, const Eigen::VectorXd& p0,
                             ErrorScale scale, const LmOptions& opt) {
  LmResult out;
  const int n = static_cast<int>(p0.size());
  out.params = p0;
  out.std_error = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
  out.dof = n_residuals - n;
  if (n < 1 || n_residuals < n) {
    out.status = FitStatus::NotAttempted;
    out.message = "fewer residuals than parameters";
    return out;
  }
  LmFunctor fun;
  fun.f = &f;
  fun.n_in = n;
  fun.n_out = n_residuals;
  Eigen::VectorXd r0;
  if (fun(p0, r0) != 0) {
    out.status = FitStatus::Failed;
    out.message = "residuals not finite at the starting point";
    return out;
  }
  using ND = Eigen::NumericalDiff<LmFunctor, Eigen::Central>;
  ND nd(fun);
  Eigen::LevenbergMarquardt<ND> lm(nd);
  lm.parameters.ftol = opt.tolerance;
  lm.parameters.xtol = opt.tolerance;
  lm.parameters.maxfev = opt.max_function_evaluations;
  Eigen::VectorXd x = p0;
  const auto st = lm.minimize(x);
  out.params = x;
  out.evaluations = static_cast<int>(lm.nfev);
  using namespace Eigen::LevenbergMarquardtSpace;
  switch (st) {
    case RelativeReductionTooSmall:
    case RelativeErrorTooSmall:
    case RelativeErrorAndReductionTooSmall:
    case CosinusTooSmall:
    case FtolTooSmall:  // tolerance below round-off: converged as far as doubles allow
    case XtolTooSmall:
    case GtolTooSmall:
      out.status = FitStatus::Converged;
      break;
    case TooManyFunctionEvaluation:
      out.status = FitStatus::NotConverged;
      out.message = "function-evaluation budget exhausted";
      break;
    default:
      out.status = FitStatus::Failed;
      out.message = "Levenberg-Marquardt stopped with status " + std::to_string(int(st));
      break;
  }
  Eigen::VectorXd r;
  if (fun(x, r) != 0) {
    out.status = FitStatus::Failed;
    out.message = "residuals not finite at the solution";
    return out;
  }
  out.rss = r.squaredNorm();
  Eigen::MatrixXd J(n_residuals, n);
  nd.df(x, J);
  const Eigen::MatrixXd JtJ = J.transpose() * J;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(JtJ);
  if (lu.isInvertible()) {
    const Eigen::MatrixXd cov = lu.inverse();
    double s2 = 1.0;
    if (scale == ErrorScale::FromResiduals) s2 = out.dof > 0 ? out.rss / out.dof : std::numeric_limits<double>::quiet_NaN();
    out.std_error = (cov.diagonal().array().abs() * s2).sqrt();
  }
  return out;
}

double student_t_quantile(double p, double dof) {
  boost::math::students_t dist(dof);
  return boost::math::quantile(dist, p);
}

LinearFit linear_regression(const std::vector<double>& x, const std::vector<double>& y, double confidence) {
  LinearFit fit;
  const std::size_t n = std::min(x.size(), y.size());
  fit.n = static_cast<int>(n);
  if (n < 3) return fit;
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < n; ++k) {
    mx += x[k];
    my += y[k];
  }
  mx /= double(n);
  my /= double(n);
  double sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < n; ++k) {
    sxx += (x[k] - mx) * (x[k] - mx);
    sxy += (x[k] - mx) * (y[k] - my);
  }
  if (!(sxx > 0)) return fit;
  fit.slope = sxy / sxx;
  fit.intercept = my - fit.slope * mx;
  double rss = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double e = y[k] - fit.intercept - fit.slope * x[k];
    rss += e * e;
  }
  const double s2 = rss / double(n - 2);
  fit.slope_se = std::sqrt(s2 / sxx);
  fit.intercept_se = std::sqrt(s2 * (1.0 / double(n) + mx * mx / sxx));
  fit.t_quantile = student_t_quantile(0.5 * (1.0 + confidence), double(n - 2));
  fit.slope_ci_low = fit.slope - fit.t_quantile * fit.slope_se;
  fit.slope_ci_high = fit.slope + fit.t_quantile * fit.slope_se;
  fit.ok = std::isfinite(fit.slope) && std::isfinite(fit.slope_se);
  return fit;
}

void PowerLawOptions::validate() const {
  if (!(x_min > 0 && x_max > x_min && std::isfinite(x_max)))
    throw InputError("power-law fit: need 0 < x_min < x_max (in d)");
  if (bins < 3) throw InputError("power-law fit: need at least 3 bins");
  if (!(confidence > 0 && confidence < 1)) throw InputError("power-law fit: confidence must lie in (0, 1)");
}

PowerLawFit fit_dzdr_power_law(const std::vector<double>& distances, double n_ref, const PowerLawOptions& opt) {
  opt.validate();
  PowerLawFit out;
  const double lx0 = std::log(opt.x_min), lx1 = std::log(opt.x_max);
  const double dl = (lx1 - lx0) / opt.bins;
  std::vector<double> count(opt.bins, 0.0);
  for (double r : distances) {
    const double x = r - 1.0;
    if (!(x >= opt.x_min && x < opt.x_max)) continue;
    const int b = std::min(opt.bins - 1, static_cast<int>((std::log(x) - lx0) / dl));
    count[b] += 1.0;
  }
  std::vector<double> lx, ly;
  for (int b = 0; b < opt.bins; ++b) {
    const double a = std::exp(lx0 + b * dl), c = std::exp(lx0 + (b + 1) * dl);
    const double centre = std::sqrt(a * c);
    const double rate = n_ref > 0 ? count[b] / (n_ref * (c - a)) : 0.0;
    out.x.push_back(centre);
    out.dzdr.push_back(rate);
    if (count[b] > 0) {
      lx.push_back(std::log(centre));
      ly.push_back(std::log(rate));
    }
  }
  out.points = static_cast<int>(lx.size());
  if (lx.size() < 3) {
    out.message = "fewer than 3 non-empty bins in [d + x_min, d + x_max]";
    return out;
  }
  const LinearFit lf = linear_regression(lx, ly, opt.confidence);
  if (!lf.ok) {
    out.status = FitStatus::Failed;
    out.message = "degenerate regression";
    return out;
  }
  out.alpha = lf.slope + 1.0;
  out.ci_low = lf.slope_ci_low + 1.0;
  out.ci_high = lf.slope_ci_high + 1.0;
  out.z1 = std::exp(lf.intercept) / out.alpha;
  out.status = FitStatus::Converged;
  return out;
}

ErfFit fit_erf_step(const std::vector<double>& r, const std::vector<double>& z, ErfCentre centre) {
  ErfFit out;
  const int m = static_cast<int>(std::min(r.size(), z.size()));
  const int np = centre == ErfCentre::Free ? 3 : 2;
  if (m < np + 2) {
    out.message = "too few points below contact";
    return out;
  }
  const double z_end = z[m - 1];
  if (!(z_end > 0)) {
    out.message = "z(r) is zero below contact: nothing to deconvolve";
    return out;
  }
  // Width guess: distance from the last point back to where z(r) falls below a third of z_end.
  double r_third = r[0];
  for (int k = m - 1; k >= 0; --k)
    if (z[k] < z_end / 3.0) {
      r_third = r[k];
      break;
    }
  const double sigma0 = std::max(r[m - 1] - r_third, 1e-4);
  const auto model = [centre](const Eigen::VectorXd& p, double rr) {
    const double r0 = centre == ErfCentre::Free ? p[2] : 1.0;
    const double s = std::abs(p[1]) + 1e-300;
    return 0.5 * p[0] * (1.0 + std::erf((rr - r0) / (std::numbers::sqrt2 * s)));
  };
  ResidualFunction f = [&](const Eigen::VectorXd& p, Eigen::VectorXd& res) {
    for (int k = 0; k < m; ++k) res[k] = model(p, r[k]) - z[k];
  };
  Eigen::VectorXd p0(np);
  p0[0] = 2.0 * z_end;
  p0[1] = sigma0;
  if (np == 3) p0[2] = r[m - 1];
  const LmResult lm = levenberg_marquardt(f, m, p0, ErrorScale::FromResiduals);
  out.status = lm.status;
  out.message = lm.message;
  out.amplitude = lm.params[0];
  out.amplitude_se = lm.std_error[0];
  out.width = std::abs(lm.params[1]);
  out.centre = np == 3 ? lm.params[2] : 1.0;
  out.rss = lm.rss;
  return out;
}

double isostatic_free_volume_z_star() { return 4.0 / (2.0 - std::sqrt(3.0)); }

namespace {
// log of the unnormalised weight, −inf outside the support z < z*.
double log_w_gc(int z, double zs) {
  if (!(z < zs)) return -std::numeric_limits<double>::infinity();
  if (z == 0) return 0.0;
  return z * std::log(4.0 * std::numbers::pi * (zs - z) / zs) - std::lgamma(z + 1.0);
}
double log_w_lambda(int z, double lambda, double zs) {
  if (!(z < zs)) return -std::numeric_limits<double>::infinity();
  if (z == 0) return 0.0;
  return z * std::log(zs - z) - std::lgamma(z + 1.0) - lambda * z;
}
template <class W>
std::vector<double> normalised(W w, double zs, int z_max) {
  const int z_top = std::max(z_max, static_cast<int>(std::ceil(zs)));
  std::vector<double> lw(z_top + 1);
  double mx = -std::numeric_limits<double>::infinity();
  for (int z = 0; z <= z_top; ++z) mx = std::max(mx, lw[z] = w(z));
  double sum = 0;
  for (int z = 0; z <= z_top; ++z) sum += std::exp(lw[z] - mx);
  std::vector<double> p(z_max + 1);
  for (int z = 0; z <= z_max; ++z) p[z] = std::exp(lw[z] - mx) / sum;
  return p;
}

PzFit fit_pz(const std::vector<double>& counts, const std::string& form,
             const std::function<std::vector<double>(double, int)>& pmf, double p0) {
  PzFit out;
  out.form = form;
  double total = 0;
  int z_obs = 0;
  for (std::size_t z = 0; z < counts.size(); ++z) {
    total += counts[z];
    if (counts[z] > 0) z_obs = static_cast<int>(z);
  }
  int distinct = 0;
  for (double c : counts) distinct += c > 0;
  if (total <= 0 || distinct < 2) {
    out.message = "fewer than two distinct contact numbers";
    return out;
  }
  const int z_fit = std::max(z_obs, 15);
  const ResidualFunction f = [&](const Eigen::VectorXd& p, Eigen::VectorXd& res) {
    const auto pm = pmf(p[0], z_fit);
    for (int z = 0; z <= z_fit; ++z) {
      const double n = z < static_cast<int>(counts.size()) ? counts[z] : 0.0;
      const double e = total * pm[z];
      // Pearson χ²; the floor keeps a bin that the model forbids (z ≥ z*) finite but expensive.
      res[z] = (n - e) / std::sqrt(std::max(e, 1e-3));
    }
  };
  Eigen::VectorXd x0(1);
  x0[0] = p0;
  const LmResult lm = levenberg_marquardt(f, z_fit + 1, x0, ErrorScale::Unit);
  out.status = lm.status;
  out.message = lm.message;
  out.chi2 = lm.rss;
  out.dof = distinct - 1 - 1;
  const auto pm = pmf(lm.params[0], static_cast<int>(counts.size()) - 1);
  out.model = pm;
  if (form == "lambda") {
    out.lambda = lm.params[0];
    out.lambda_se = lm.std_error[0];
  } else {
    out.z_star = lm.params[0];
    out.z_star_se = lm.std_error[0];
  }
  return out;
}
}  // namespace

std::vector<double> pz_grand_canonical(double z_star, int z_max) {
  return normalised([z_star](int z) { return log_w_gc(z, z_star); }, z_star, z_max);
}
std::vector<double> pz_lambda(double lambda, double z_star, int z_max) {
  return normalised([=](int z) { return log_w_lambda(z, lambda, z_star); }, z_star, z_max);
}

PzFit fit_pz_grand_canonical(const std::vector<double>& counts, double z_star_guess) {
  return fit_pz(counts, "grand_canonical", [](double zs, int zm) { return pz_grand_canonical(zs, zm); },
                z_star_guess);
}

PzFit fit_pz_lambda(const std::vector<double>& counts, double z_star) {
  PzFit out = fit_pz(counts, "lambda", [z_star](double l, int zm) { return pz_lambda(l, z_star, zm); }, 0.0);
  out.z_star = z_star;
  return out;
}

}  // namespace packrelax::analysis
