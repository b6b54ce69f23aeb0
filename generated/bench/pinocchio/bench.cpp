// Pinocchio side of the side-by-side benchmark (generated/bench/pinocchio/run.sh).
//
// Times, over 4,096 seeded random states cycled in order (the same count as `aerobat bench
// --cold`), the median ns per call of
//   mcg:      crba + computeCoriolisMatrix + computeGeneralizedGravity
//   observer: the same three, then M v and Cᵀ v − g (the momentum observer's terms)
// and, with --check, prints one state and its joint-space mass block M_θθ (independent of the
// floating-base velocity convention) as JSON, for the script to compare with `aerobat dynamics`.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "model.hpp"

using Clock = std::chrono::steady_clock;

template <class F>
static double median_ns(F&& f, std::size_t pool) {
  std::size_t calls = 1, i = 0;
  for (;;) {  // batch of about 0.1 ms, as `aerobat bench`
    auto t = Clock::now();
    for (std::size_t k = 0; k < calls; ++k) f(i++ % pool);
    if (std::chrono::duration<double>(Clock::now() - t).count() > 1e-4 || calls > (1u << 24)) break;
    calls *= 2;
  }
  std::vector<double> s;
  for (int b = 0; b < 501; ++b) {
    auto t = Clock::now();
    for (std::size_t k = 0; k < calls; ++k) f(i++ % pool);
    s.push_back(std::chrono::duration<double, std::nano>(Clock::now() - t).count() / calls);
  }
  std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
  return s[s.size() / 2];
}

int main(int argc, char** argv) {
  using namespace pinocchio;
  const Model model = build_model();
  Data data(model);
  const std::size_t pool = 4096;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::VectorXd> qs, vs;
  for (std::size_t k = 0; k < pool; ++k) {
    Eigen::VectorXd q = randomConfiguration(model, -M_PI * Eigen::VectorXd::Ones(model.nq),
                                            M_PI * Eigen::VectorXd::Ones(model.nq));
    Eigen::VectorXd v(model.nv);
    for (int i = 0; i < model.nv; ++i) v[i] = (FLOATING && i < 6 ? 3.0 : 33.0) * u(rng);
    qs.push_back(q);
    vs.push_back(v);
  }
  if (argc > 1 && std::strcmp(argv[1], "--check") == 0) {
    const Eigen::VectorXd& q = qs[0];
    crba(model, data, q);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
    const int off_q = FLOATING ? 7 : 0, off_v = FLOATING ? 6 : 0;
    std::vector<double> theta(NJ);
    for (int j = 0; j < NJ; ++j) theta[COORD_OF_JOINT[j]] = q[off_q + j];
    std::printf("{");
    if (FLOATING) {
      Eigen::Quaterniond quat(q[6], q[3], q[4], q[5]);
      Eigen::Matrix3d r = quat.normalized().toRotationMatrix();
      std::printf("\"R\": [");
      for (int i = 0; i < 9; ++i) std::printf("%s%.17g", i ? ", " : "", r(i / 3, i % 3));
      std::printf("], \"p\": [%.17g, %.17g, %.17g], ", q[0], q[1], q[2]);
    }
    std::printf("\"theta\": [");
    for (int j = 0; j < NJ; ++j) std::printf("%s%.17g", j ? ", " : "", theta[j]);
    std::printf("], \"v\": [");
    for (int i = 0; i < off_v + NJ; ++i) std::printf("%s0", i ? ", " : "");
    std::printf("], \"Mjj\": [");
    // Row-major in the model's coordinate order.
    for (int a = 0; a < NJ; ++a)
      for (int b = 0; b < NJ; ++b) {
        int ja = -1, jb = -1;
        for (int j = 0; j < NJ; ++j) {
          if (COORD_OF_JOINT[j] == a) ja = j;
          if (COORD_OF_JOINT[j] == b) jb = j;
        }
        std::printf("%s%.17g", (a || b) ? ", " : "", data.M(off_v + ja, off_v + jb));
      }
    std::printf("]}\n");
    return 0;
  }
  Eigen::VectorXd p(model.nv), x(model.nv);
  const double mcg = median_ns(
      [&](std::size_t i) {
        crba(model, data, qs[i]);
        computeCoriolisMatrix(model, data, qs[i], vs[i]);
        computeGeneralizedGravity(model, data, qs[i]);
        asm volatile("" : : "r"(data.M.data()), "r"(data.C.data()), "r"(data.g.data()) : "memory");
      },
      pool);
  const double obs = median_ns(
      [&](std::size_t i) {
        crba(model, data, qs[i]);
        data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
        computeCoriolisMatrix(model, data, qs[i], vs[i]);
        computeGeneralizedGravity(model, data, qs[i]);
        p.noalias() = data.M * vs[i];
        x.noalias() = data.C.transpose() * vs[i];
        x -= data.g;
        asm volatile("" : : "r"(p.data()), "r"(x.data()) : "memory");
      },
      pool);
  std::printf("{\"pinocchio_mcg_ns\": %.1f, \"pinocchio_observer_ns\": %.1f}\n", mcg, obs);
  return 0;
}
