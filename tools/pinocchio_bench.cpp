// Same-machine timing of Pinocchio's C++ algorithms, for comparison with
// `cargo bench -p ppc-dynamics`. Build and run with tools/pinocchio_bench.sh (needs
// `pip install pin` and Debian's libeigen3-dev). Models are exported from robots/*.urdf by
// Pinocchio's Python bindings to its binary format (the pip wheel ships no urdfdom headers,
// so the URDF parser is not called from C++). Calls cycle through 64 random states.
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
// Each figure: the minimum (and the median) over 201 repetitions of 2,000 calls. The minimum
// is robust to a loaded machine (the repetitions that were not preempted); the median shows
// the load.
struct Time { double min, median; };
template <class F> Time timeit(F f) {
  const int N = 2000; std::vector<double> r;
  for (int rep = 0; rep < 201; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < N; ++i) f(i);
    auto t1 = std::chrono::steady_clock::now();
    r.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / N);
  }
  std::sort(r.begin(), r.end()); return Time{r.front(), r[r.size()/2]};
}
int main(int argc, char** argv) {
  for (int k = 1; k < argc; ++k) {
    Model m; m.loadFromBinary(argv[k]); Data d(m);
    const int S = 64; std::vector<Eigen::VectorXd> qs, vs, as;
    for (int i = 0; i < S; ++i) { qs.push_back(randomConfiguration(m, -Eigen::VectorXd::Ones(m.nq), Eigen::VectorXd::Ones(m.nq)));
      vs.push_back(Eigen::VectorXd::Random(m.nv)); as.push_back(Eigen::VectorXd::Random(m.nv)); }
    Model m0 = m; m0.gravity.setZero(); Data d0(m0); const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m.nv);
    struct Row { const char* name; Time t; };
    std::vector<Row> rows = {
      {"rnea", timeit([&](int i){ rnea(m, d, qs[i%S], vs[i%S], as[i%S]); })},
      {"crba(local)", timeit([&](int i){ crba(m, d, qs[i%S], Convention::LOCAL); })},
      {"crba(world)", timeit([&](int i){ crba(m, d, qs[i%S], Convention::WORLD); })},
      // M(q) a as inverse dynamics at zero velocity and zero gravity (our mass_times).
      {"M*a(rnea,v=0,g=0)", timeit([&](int i){ rnea(m0, d0, qs[i%S], zero, as[i%S]); })},
      {"aba(local)", timeit([&](int i){ aba(m, d, qs[i%S], vs[i%S], as[i%S], Convention::LOCAL); })},
      {"aba(world)", timeit([&](int i){ aba(m, d, qs[i%S], vs[i%S], as[i%S], Convention::WORLD); })},
      {"coriolis", timeit([&](int i){ computeCoriolisMatrix(m, d, qs[i%S], vs[i%S]); })},
      {"nle", timeit([&](int i){ nonLinearEffects(m, d, qs[i%S], vs[i%S]); })},
      {"gravity", timeit([&](int i){ computeGeneralizedGravity(m, d, qs[i%S]); })},
    };
    printf("%s nv=%d (ns per call, min / median)\n", argv[k], (int)m.nv);
    for (auto& r : rows) printf("  %-18s %6.0f / %6.0f\n", r.name, r.t.min, r.t.median);
  }
}
