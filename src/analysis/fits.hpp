#pragma once
// Statistical fits of the analysis (paper §V–VIII). Nonlinear fits use Eigen's maintained
// Levenberg–Marquardt (unsupported/Eigen/NonLinearOptimization, MINPACK lmder with a central
// finite-difference Jacobian); the power law is an ordinary linear regression in log–log space.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace packrelax::analysis {

enum class FitStatus : std::uint8_t {
  NotAttempted,  // not enough data (message says why)
  Converged,     // the solver met one of its convergence tests
  NotConverged,  // evaluation budget exhausted; parameters are the last iterate
  Failed,        // improper input / non-finite residuals
};
const char* to_string(FitStatus s);

// ---------------------------------------------------------------------------------------------
// Generic least squares: minimise Σ r_k(p)² over p.
struct LmOptions {
  int max_function_evaluations = 4000;
  double tolerance = 1e-12;  // MINPACK ftol = xtol
};
struct LmResult {
  Eigen::VectorXd params;
  Eigen::VectorXd std_error;  // sqrt(diag((JᵀJ)⁻¹)) × scale, scale = 1 or sqrt(rss/dof) (see below)
  double rss = 0;             // Σ r_k² at the solution
  int dof = 0;                // residuals − parameters
  int evaluations = 0;
  FitStatus status = FitStatus::NotAttempted;
  std::string message;
};
using ResidualFunction = std::function<void(const Eigen::VectorXd& params, Eigen::VectorXd& residuals)>;
enum class ErrorScale : std::uint8_t {
  FromResiduals,  // residuals are unweighted: σ² estimated as rss/dof
  Unit,           // residuals are already divided by their σ (χ²)
};
LmResult levenberg_marquardt(const ResidualFunction& f, int n_residuals, const Eigen::VectorXd& p0,
                             ErrorScale scale = ErrorScale::FromResiduals, const LmOptions& opt = {});

// ---------------------------------------------------------------------------------------------
// Ordinary least squares y = a + b x with Student-t confidence interval on b.
struct LinearFit {
  double intercept = 0, slope = 0;
  double slope_se = 0, intercept_se = 0;
  int n = 0;
  double t_quantile = 0;  // t_{(1+confidence)/2, n−2}
  double slope_ci_low = 0, slope_ci_high = 0;
  bool ok = false;
};
LinearFit linear_regression(const std::vector<double>& x, const std::vector<double>& y, double confidence = 0.95);
// Quantile of Student's t distribution with `dof` degrees of freedom (Boost.Math).
double student_t_quantile(double p, double dof);

// ---------------------------------------------------------------------------------------------
// Power law above contact (paper eqs. powLaw1/2): z(r) = z_c + z_1 (r − d)^α ⇒
//   dz/dr = z_1 α (r − d)^{α−1}.
// dz/dr is estimated in log-spaced bins of x = r − d over [x_min, x_max] as
//   (number of centres in the bin per reference sphere) / (bin width),
// and log(dz/dr) = log(z_1 α) + (α − 1) log x is fitted by OLS at the bins' geometric centres
// (empty bins dropped). α = slope + 1 with its `confidence` Student-t interval.
struct PowerLawOptions {
  double x_min = 0.01;  // [d]
  double x_max = 0.4;   // [d] (paper: r ∈ [d, 1.4d])
  int bins = 16;
  double confidence = 0.95;
  void validate() const;
};
struct PowerLawFit {
  double alpha = 0, ci_low = 0, ci_high = 0, z1 = 0;
  int points = 0;
  FitStatus status = FitStatus::NotAttempted;
  std::string message;
  std::vector<double> x, dzdr;  // the binned curve (x in d, dz/dr in 1/d), empty bins included as 0
};
// `distances` (sorted or not) are centre distances in units of d from each reference sphere to its
// neighbours; `n_ref` the number of reference spheres.
PowerLawFit fit_dzdr_power_law(const std::vector<double>& distances, double n_ref, const PowerLawOptions& opt);

// ---------------------------------------------------------------------------------------------
// Deconvolution estimate of the contact number (AstePRE05, paper §VI.B): below contact, z(r) is
// taken as the jump z_DE at r0 convolved with a Gaussian of width σ (polydispersity, noise):
//   z(r) ≈ (z_DE/2) [1 + erf((r − r0)/(√2 σ))],   fitted to z(r) for r < d.
// Default AtContact: a monodisperse sample has its contact distance at d by definition, and
// polydispersity/position noise smear it symmetrically, so z(d) = z_DE/2. With only r < d in the
// fit, a free centre is badly determined (it can run above d and inflate z_DE many-fold: the
// Finney packing gives z_DE ≈ 32 that way) — Free is offered for comparison, not as the default.
enum class ErfCentre : std::uint8_t {
  AtContact,  // r0 = d (default)
  Free,       // r0 fitted
};
struct ErfFit {
  double amplitude = 0, centre = 0, width = 0;  // z_DE, r0 [d], σ [d]
  double amplitude_se = 0;
  double rss = 0;
  FitStatus status = FitStatus::NotAttempted;
  std::string message;
};
ErfFit fit_erf_step(const std::vector<double>& r, const std::vector<double>& z, ErfCentre centre);

// ---------------------------------------------------------------------------------------------
// Distribution of the number of contacts (paper §VIII).
//   grand canonical: p(z) = c/Γ(z+1) · (4π (z* − z)/z*)^z,  z* free,
//   λ form:          p(z) = c (z* − z)^z / Γ(z+1) · e^{−λz},  z* = 4/(2 − √3) fixed,
// c normalises Σ_z p(z) = 1 over the integers 0 ≤ z < z* (p = 0 for z ≥ z*).
// Fit: minimum Pearson χ² = Σ_z (n_z − N p_z)² / (N p_z) over z = 0 … max(z_obs, 15), solved by LM
// (asymptotically equivalent to maximum likelihood); parameter errors from (JᵀJ)⁻¹ (χ² scale).
double isostatic_free_volume_z_star();  // 4/(2 − √3) ≈ 14.93
std::vector<double> pz_grand_canonical(double z_star, int z_max);               // p(0..z_max)
std::vector<double> pz_lambda(double lambda, double z_star, int z_max);         // p(0..z_max)
struct PzFit {
  std::string form;  // "grand_canonical" or "lambda"
  double z_star = 0, z_star_se = 0;
  double lambda = 0, lambda_se = 0;
  double chi2 = 0;
  int dof = 0;
  FitStatus status = FitStatus::NotAttempted;
  std::string message;
  std::vector<double> model;  // fitted p(z), z = 0 … counts.size() − 1
};
PzFit fit_pz_grand_canonical(const std::vector<double>& counts, double z_star_guess = 14.5);
PzFit fit_pz_lambda(const std::vector<double>& counts, double z_star = isostatic_free_volume_z_star());

}  // namespace packrelax::analysis
