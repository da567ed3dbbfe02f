// Prints the ASE reference tables of docs/numerics.md: the Goland wing (natural
// frequencies, RFA fit error per column class for 2, 4, 6 lags, flutter
// speed and frequency from the eigenvalues, both forms) and the alpha sweeps
// of the 40- and 120-state examples ([H] Sec. X.B, XI trends).
//   build/ase_tables
#include <chrono>
#include <cmath>
#include <cstdio>

#include "reduction/alpha_sweep.h"
#include "aeroelastic/flutter.h"
#include "core/thread_pool.h"
#include "aeroelastic/wing_generator.h"

using namespace ase;

int main() {
  std::printf("Goland wing (published: 49.6 / 97.0 rad/s; flutter 137.2 m/s, 70.7 rad/s)\n\n");
  std::printf("| form | modes | lags | states | w1, w2 (rad/s) | RFA error modes / controls / gusts | flutter V (m/s) | omega (rad/s) | dV, dw |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (AseForm form : {AseForm::kHammerand, AseForm::kNasa}) {
    for (int lags : {2, 4, 6}) {
      WingParameters p = wing_preset("goland");
      p.form = form;
      p.modes = form == AseForm::kHammerand ? 5 : 4;
      p.lags = lags;
      const GeneratedWing g = generate_wing(p);
      const int e = form == AseForm::kHammerand ? 1 : 0;  // skip the flap's rigid mode
      FlutterOptions o;
      o.from = 60;
      o.to = 200;
      o.points = 29;
      const FlutterResult r = analyze_flutter(g.model, o);
      const StateSpace sys = assemble(g.model);
      char fit[96];
      if (form == AseForm::kHammerand) {
        std::snprintf(fit, sizeof fit, "%.2f%% / - / -", 100 * g.fit.modes);
      } else {
        std::snprintf(fit, sizeof fit, "%.2f%% / %.2f%% / %.2f%%", 100 * g.fit.modes, 100 * g.fit.controls,
                      100 * g.fit.gusts);
      }
      std::printf("| %s | %d | %d | %d | %.2f, %.2f | %s | %.2f | %.2f | %+.2f%%, %+.2f%% |\n",
                  to_string(form).c_str(), p.modes, lags, sys.n(), g.natural_frequencies(e),
                  g.natural_frequencies(e + 1), fit, r.flutter ? r.flutter->velocity : NAN,
                  r.flutter ? r.flutter->frequency : NAN,
                  r.flutter ? 100 * (r.flutter->velocity / 137.2 - 1) : NAN,
                  r.flutter ? 100 * (r.flutter->frequency / 70.7 - 1) : NAN);
    }
  }
  ThreadPool pool(0);
  for (const char* kind : {"wing40", "s4t120"}) {
    const GeneratedWing g = generate_wing(wing_preset(kind));
    const StateSpace sys = assemble_for_outputs(g.model, {OutputKind::kDisplacement});
    AlphaSweepOptions o;
    o.alphas = {1, 10, 100, 1000, 1e4, 1e5};
    o.output_kinds = {OutputKind::kDisplacement, OutputKind::kVelocity, OutputKind::kAcceleration};
    o.sensitivity = false;
    const auto t0 = std::chrono::steady_clock::now();
    const AlphaSweepResult r = alpha_sweep(sys, o, &pool);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("\n%s: %d states, %d inputs, %d outputs, V = %.0f m/s (sweep %.2f s)\n\n", kind, sys.n(), sys.m(),
                sys.p(), g.model.flight.velocity, s);
    std::printf("| alpha | cond(A~) | eps_c | eps_o displacement | eps_o velocity | eps_o acceleration |\n");
    std::printf("|---|---|---|---|---|---|\n");
    for (const AlphaPoint& pt : r.points) {
      std::printf("| %g | %.3g | %.3g | %.3g | %.3g | %.3g |\n", pt.alpha, pt.cond_A_tilde, pt.eps_c,
                  pt.outputs[0].eps_o, pt.outputs[1].eps_o, pt.outputs[2].eps_o);
    }
    std::printf("recommended alpha: %g\n", r.recommended_alpha);
  }
  return 0;
}
