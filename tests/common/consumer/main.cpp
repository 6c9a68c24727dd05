// Uses a few entry points of every installed header kind; exits non-zero on a wrong answer.
#include <clearcert/conformal.hpp>
#include <clearcert/error.hpp>
#include <clearcert/fingerprint.hpp>
#include <clearcert/geometry.hpp>
#include <clearcert/trajectory.hpp>
#include <cmath>
#include <cstdio>
#include <vector>

int main() {
  const clearcert::Box car{4.0, 2.0};
  const double d = clearcert::signed_distance({0, 0, 0}, car, {10, 5, 0}, car);
  const double h_c = clearcert::certified_margin({0, 0, 0}, car, {10, 5, 0}, car, {}, 10.0);
  const std::vector<clearcert::Pose> ego = {{0, 0, 0}}, agent = {{10, 5, 0}};
  const std::vector<clearcert::Box> boxes = {car};
  double batched = 0;
  clearcert::certified_margins({1, 1, ego, car}, {1, 1, 1, agent, boxes, {}}, {}, {&batched, 1});
  bool threw = false;
  try {
    clearcert::conformal_rank(10, 1.5);
  } catch (const clearcert::InvalidArgument& e) {
    threw = e.field() == "eta";
  }
  const bool ok = std::abs(d - std::hypot(6.0, 3.0)) < 1e-12 && h_c <= 6.0 &&
                  std::abs(batched - h_c) < 1e-12 && clearcert::conformal_rank(9, 0.1) == 9u &&
                  clearcert::planner_fingerprint({}).size() == 16 && threw;
  std::printf("consumer: d*=%.6f h_c=%.6f %s\n", d, h_c, ok ? "ok" : "WRONG");
  return ok ? 0 : 1;
}
