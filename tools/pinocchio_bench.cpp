// Same-machine timing of Pinocchio's C++ algorithms, for comparison with
// `cargo bench -p ppc-dynamics`. Build and run with tools/pinocchio_bench.sh (needs
// `pip install pin` and Debian's libeigen3-dev). Models are exported from robots/*.urdf by
// Pinocchio's Python bindings to its binary format (the pip wheel ships no urdfdom headers,
// so the URDF parser is not called from C++). Each figure is the median over 15 repetitions
// of 20,000 calls cycling through 64 random states.
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <chrono>
#include <cstdio>
#include <vector>
#include <algorithm>
using namespace pinocchio;
template <class F> double timeit(F f) {
  const int N = 20000; std::vector<double> r;
  for (int rep = 0; rep < 15; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < N; ++i) f(i);
    auto t1 = std::chrono::steady_clock::now();
    r.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / N);
  }
  std::sort(r.begin(), r.end()); return r[r.size()/2];
}
int main(int argc, char** argv) {
  for (int k = 1; k < argc; ++k) {
    Model m; m.loadFromBinary(argv[k]); Data d(m);
    const int S = 64; std::vector<Eigen::VectorXd> qs, vs, as;
    for (int i = 0; i < S; ++i) { qs.push_back(randomConfiguration(m, -Eigen::VectorXd::Ones(m.nq), Eigen::VectorXd::Ones(m.nq)));
      vs.push_back(Eigen::VectorXd::Random(m.nv)); as.push_back(Eigen::VectorXd::Random(m.nv)); }
    double t_rnea = timeit([&](int i){ rnea(m, d, qs[i%S], vs[i%S], as[i%S]); });
    double t_crba = timeit([&](int i){ crba(m, d, qs[i%S], Convention::WORLD); });
    double t_crbal = timeit([&](int i){ crba(m, d, qs[i%S], Convention::LOCAL); });
    double t_aba = timeit([&](int i){ aba(m, d, qs[i%S], vs[i%S], as[i%S], Convention::LOCAL); });
    double t_abaw = timeit([&](int i){ aba(m, d, qs[i%S], vs[i%S], as[i%S], Convention::WORLD); });
    double t_cor = timeit([&](int i){ computeCoriolisMatrix(m, d, qs[i%S], vs[i%S]); });
    double t_nle = timeit([&](int i){ nonLinearEffects(m, d, qs[i%S], vs[i%S]); });
    double t_g = timeit([&](int i){ computeGeneralizedGravity(m, d, qs[i%S]); });
    printf("%s nv=%d rnea %.0f crba(world) %.0f crba(local) %.0f aba(local) %.0f aba(world) %.0f coriolis %.0f nle %.0f gravity %.0f ns\n",
      argv[k], (int)m.nv, t_rnea, t_crba, t_crbal, t_aba, t_abaw, t_cor, t_nle, t_g);
  }
}
