// One check per dependency: each library is not only found but does real work.
#include <gtest/gtest.h>
#include <omp.h>

#include <CLI/CLI.hpp>
#include <Eigen/CholmodSupport>
#include <Eigen/Sparse>
#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <nlohmann/json.hpp>

namespace packrelax::smoke {
int cgal_delaunay_cells_of_cube_with_centre();
}

TEST(Smoke, CholmodSolvesA1DLaplacian) {
  const int n = 200;
  Eigen::SparseMatrix<double> A(n, n);
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, 2.0);
    if (i > 0) t.emplace_back(i, i - 1, -1.0);
    if (i + 1 < n) t.emplace_back(i, i + 1, -1.0);
  }
  A.setFromTriplets(t.begin(), t.end());
  Eigen::VectorXd x_true = Eigen::VectorXd::LinSpaced(n, -1.0, 1.0);
  Eigen::VectorXd b = A * x_true;
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>> llt(A);
  ASSERT_EQ(llt.info(), Eigen::Success);
  Eigen::VectorXd x = llt.solve(b);
  EXPECT_LT((x - x_true).norm() / x_true.norm(), 1e-10);
}

// min (x-1)^2 + (y-2)^2  s.t.  x + y = 1  →  x = 0, y = 1.
class ToyNlp : public Ipopt::TNLP {
 public:
  double x_out[2] = {0, 0};
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = 2; m = 1; nnz_jac = 2; nnz_h = 2; style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index, Ipopt::Number* gl,
                       Ipopt::Number* gu) override {
    xl[0] = xl[1] = -1e19; xu[0] = xu[1] = 1e19; gl[0] = gu[0] = 1.0;
    return true;
  }
  bool get_starting_point(Ipopt::Index, bool, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override {
    x[0] = x[1] = 0.0;
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = (x[0] - 1) * (x[0] - 1) + (x[1] - 2) * (x[1] - 2);
    return true;
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    g[0] = 2 * (x[0] - 1); g[1] = 2 * (x[1] - 2);
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    g[0] = x[0] + x[1];
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index, Ipopt::Index* r,
                  Ipopt::Index* c, Ipopt::Number* v) override {
    if (v == nullptr) { r[0] = 0; c[0] = 0; r[1] = 0; c[1] = 1; }
    else { v[0] = 1; v[1] = 1; }
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Number sigma, Ipopt::Index, const Ipopt::Number*,
              bool, Ipopt::Index, Ipopt::Index* r, Ipopt::Index* c, Ipopt::Number* v) override {
    if (v == nullptr) { r[0] = 0; c[0] = 0; r[1] = 1; c[1] = 1; }
    else { v[0] = 2 * sigma; v[1] = 2 * sigma; }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*,
                         Ipopt::Number, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    x_out[0] = x[0]; x_out[1] = x[1];
  }
};

TEST(Smoke, IpoptSolvesAnEqualityConstrainedQuadratic) {
  Ipopt::SmartPtr<ToyNlp> nlp = new ToyNlp();
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  ASSERT_EQ(app->Initialize(""), Ipopt::Solve_Succeeded);  // "" : never read a stray ./ipopt.opt
  ASSERT_EQ(app->OptimizeTNLP(nlp), Ipopt::Solve_Succeeded);
  EXPECT_NEAR(nlp->x_out[0], 0.0, 1e-7);
  EXPECT_NEAR(nlp->x_out[1], 1.0, 1e-7);
}

TEST(Smoke, CgalDelaunayOfACubeWithItsCentreHasTwelveTetrahedra) {
  // The centre joined to each of the 6 faces, each face split into 2 triangles: 12 tetrahedra.
  EXPECT_EQ(packrelax::smoke::cgal_delaunay_cells_of_cube_with_centre(), 12);
}

TEST(Smoke, JsonRoundTrips) {
  nlohmann::json j = {{"phi", 0.64}, {"z", {4, 5, 6}}};
  auto back = nlohmann::json::parse(j.dump());
  EXPECT_DOUBLE_EQ(back["phi"].get<double>(), 0.64);
  EXPECT_EQ(back["z"].size(), 3u);
}

TEST(Smoke, Cli11ParsesAnOption) {
  CLI::App app{"smoke"};
  double mu = 0;
  app.add_option("--friction", mu);
  std::vector<std::string> args = {"--friction", "0.28"};
  std::reverse(args.begin(), args.end());
  app.parse(args);
  EXPECT_DOUBLE_EQ(mu, 0.28);
}

TEST(Smoke, OpenMpReduces) {
  long sum = 0;
#pragma omp parallel for reduction(+ : sum)
  for (int i = 1; i <= 1000; ++i) sum += i;
  EXPECT_EQ(sum, 500500);
  EXPECT_GE(omp_get_max_threads(), 1);
}
