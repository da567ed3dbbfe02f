#pragma once
// Reduced-order controller synthesis by optimization, after
//   [N] V. Mukhopadhyay, J. R. Newsom, I. Abel, "A method for obtaining
//       reduced-order control laws for high-order systems using optimization
//       techniques", NASA TP-1876, 1981.
//
// Plant ([N] eqs 4-6): x' = F x + G_u u + G_w w,  y = H x + v,  y_D = H_D x,
// w, v white with intensities R_w, R_v. Controller (eqs 7-8):
// x_c' = A x_c + B y,  u = C x_c (+ D y for the residualized comparison).
// Cost (eqs 14-15): J = E[y_D^T Q1 y_D + u^T Q2 u] = tr(Q_a X_a), X_a from the
// closed-loop Lyapunov equation (11) with F_a of eq 10; gradients from the
// dual equation (20) by eqs 16-18 and, with A tied to B and C by eq 24, the
// total gradients of eq 26. Robustness recovery: a fictitious input noise of
// intensity R_u adds G_u R_u G_u^T to the plant noise (the text after eq 26).
//
// The family is split by topic; this header gathers them:
//   control/synthesis_plant.h          the plant, weights, a controller
//   control/lqg.h                      full-order LQG (App. C)
//   control/reduced_order_controller.h J, gradients, the optimizer (eqs 10-26)
//   control/modal_basis.h              modal basis, key states
//   control/closed_loop.h              truncation/residualization, closed-loop analysis

#include "control/closed_loop.h"
#include "control/lqg.h"
#include "control/modal_basis.h"
#include "control/reduced_order_controller.h"
#include "control/synthesis_plant.h"
