# A measured subset of the robustness group (make verify-robustness): lattice_ref's time step and
# Newmark's gamma, seed 1 unless said. The two findings of the elastic first peak, the quantity the step
# is expected to move (the coarse step under-resolves the abrupt start, which sets that peak). "1.0 and
# 2.4 m/s: elastic and inelastic differ": the reference and the elastic model at 1.0 and 2.4 m/s, at
# the study's step (the base setting, make verify's runs, with the elastic model at seeds 2 and 3 too)
# and at 4 times it with gamma 0.5, 0.55 and 0.6, seeds 1-3 (the finding's margin is within the
# seeds' scatter), and at 16 times it, seed 1. "0.1 m/s: elastic and inelastic behave the same": the
# reference and the elastic model at 0.1 m/s at the study's step, at 16 times it and at 4 times it
# with gamma 0.5, 0.55 and 0.6. The two findings of ft and Gt ("almost vanish" below 0.74 m/s,
# "influential again" at >= 0.74 m/s): the reference, ft x1.5 and Gt x1.5 at the five dynamic rates,
# at the study's step, at 16 times it and at 4 times it with gamma 0.5, 0.55 and 0.6.
inherit: study-robustness.yaml
study: robustness-step
title: "robustness of the failing findings to lattice_ref's time step and gamma (15 mm)"

paths:
  runs: results/study
  report: results/verification-robustness-step

groups:
  rate_series:
    runs:
      - {engine: lattice_ref, rate: [1.0, 2.4], seed: [1, 2, 3]}
      - {engine: lattice_ref, rate: [0.1, 0.35, 0.74], seed: 1}
  parametric: {enabled: false}
  elastic:
    runs:
      - {engine: lattice_ref, rate: [1.0, 2.4], seed: [1, 2, 3], variant: elastic}
      - {engine: lattice_ref, rate: 0.1, seed: 1, variant: elastic}
  robustness:
    runs:
      - {engine: lattice_ref, rate: [0.1, 0.35, 0.74, 1.0, 2.4], seed: 1, variant: [ft x1.5, Gt x1.5]}
      - {engine: lattice_ref, setup: [dt4, dt16, dt4-g0.55, dt4-g0.6], rate: [0.1, 0.35, 0.74, 1.0, 2.4],
         seed: 1, variant: [ft x1.5, Gt x1.5]}
      - {engine: lattice_ref, setup: [dt4, dt16, dt4-g0.55, dt4-g0.6], rate: [0.35, 0.74], seed: 1,
         variant: reference}
      - {engine: lattice_ref, setup: [dt4, dt16, dt4-g0.55, dt4-g0.6], rate: 0.1, seed: 1, variant: reference}
      - {engine: lattice_ref, setup: [dt4, dt16, dt4-g0.55, dt4-g0.6], rate: 0.1, seed: 1, variant: elastic,
         options: {u-end: 1.0e-3}}
      - {engine: lattice_ref, setup: [dt4, dt4-g0.55, dt4-g0.6], rate: [1.0, 2.4], seed: [1, 2, 3],
         variant: reference}
      - {engine: lattice_ref, setup: [dt4, dt4-g0.55, dt4-g0.6], rate: [1.0, 2.4], seed: [1, 2, 3],
         variant: elastic, options: {u-end: 1.0e-3}}
      - {engine: lattice_ref, setup: dt16, rate: [1.0, 2.4], variant: reference}
      - {engine: lattice_ref, setup: dt16, rate: [1.0, 2.4], variant: elastic, options: {u-end: 1.0e-3}}
