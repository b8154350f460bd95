# The quick study (make verify-quick, .ci/run): the full study (study.yaml, inherited: engines, setups,
# variants, the cross-check and remedy groups) reduced so that it runs from nothing in about 17 minutes on
# the project's 2-core machine, while every finding still gets the runs it needs: the paper's part on the
# cross-check's small L (scale 0.4, the paper's material, l_min 10 mm, 529 particles; on the full L a mesh
# coarse enough to be quick, 30 mm, has facets up to 65 mm long, too long for ft x 1.5: the law refuses it,
# l_s = 0.42 l_t = 0.069 m), seed 1, four rates (quasi-static, 0.1, 1.0, 2.4 m/s: a rate below 0.74 m/s, and
# 1.0 and 2.4 m/s for the elastic finding), both engines where a finding compares them, runs to 0.4 mm (1 mm
# scaled). Winkler's panel stays full size, at 40 mm (calibration, scaling check, predictions: YADE only).
# Its numbers are coarse: the quick study checks the workflow, not the physics.

inherit: study.yaml
study: quick
title: "quick study (small L at l_min 10 mm, seed 1, four rates; Winkler's panel at 40 mm)"

paths:
  runs: results/study-quick
  report: results/verification-quick

defaults:
  setup: small
  l_min: 0.01
  seed: 1
  options:
    u-end: 4.0e-4

groups:
  rate_series:
    runs:
      - {engine: [yade, lattice_ref], rate: [0.25e-3, 0.1, 1.0, 2.4]}
  parametric:
    runs:
      - {engine: yade, rate: [0.25e-3, 0.1, 1.0, 2.4], variant: [reference, E x1.5, ft x1.5, Gt x1.5, rho x1.5]}
  elastic:
    options: {u-end: 2.4e-4}
    runs:
      - {engine: [yade, lattice_ref], rate: [0.1, 1.0, 2.4], variant: elastic}
  ramp:
    runs:
      - {engine: yade, rate: 2.4, variant: [t0 0.02 ms, t0 0.05 ms, t0 0.1 ms]}
  particle_size:
    runs:
      - {engine: yade, rate: [0.1, 2.4], l_min: [0.007, 0.01, 0.014]}
  crosscheck:                      # two time-step levels (make test checks the same two)
    options: {u-end: 4.0e-4, stop-dissipation: null}
    runs:
      - {engine: yade, setup: small, l_min: 0.01, rate: 2.4, variant: [elastic, reference], dt_safety: [0.8, 0.4]}
      - {engine: lattice_ref, setup: small, l_min: 0.01, rate: 2.4, variant: [elastic, reference],
         dt_safety: [0.8, 0.4], dt_from: yade}
      - {engine: [yade, lattice_ref], setup: small, l_min: 0.01, rate: 2.5e-4}
  scaling_check:
    options: {stop-dissipation: null}
    runs:
      - {engine: yade, setup: panel, l_min: 0.04, rate: 0.25e-3, variant: [scaling 1, scaling 1.3]}
  winkler:
    options: {u-end: 1.1e-3, stop-dissipation: null}
    runs:
      - {engine: yade, setup: panel, l_min: 0.04, rate: 0.25e-3, seed: [2, 3], variant: fitted}
  winkler_size:
    options: {u-end: 1.1e-3, stop-dissipation: null}
    runs:
      - {engine: yade, setup: panel, rate: 0.25e-3, seed: 1, l_min: [0.03, 0.04, 0.05], variant: fitted}
  remedy:                          # the remedies at the quasi-static and the fastest rate, ft and Gt
    runs:                          # under each at 2.4 m/s
      - {engine: yade, rate: [0.25e-3, 2.4], variant: [reference, platen, elastic zone]}
      - {engine: yade, rate: 2.4, variant: [platen + ft x1.5, platen + Gt x1.5, elastic zone + ft x1.5,
                                            elastic zone + Gt x1.5]}
      - {engine: yade, rate: 2.4, variant: [elastic, platen elastic], options: {u-end: 2.4e-4}}
  rate_law:                        # the quasi-static and the fastest rate, ft and Gt under it at 2.4 m/s
    runs:
      - {engine: yade, rate: [0.25e-3, 2.4], variant: [reference, rate law]}
      - {engine: yade, rate: 2.4, variant: [ft x1.5, Gt x1.5, rate law + ft x1.5, rate law + Gt x1.5]}
      - {engine: lattice_ref, rate: 2.4, variant: [reference, rate law]}
  robustness:                      # reduced: one seed, the small L, three rates, one strip width, two steps (at two rates)
    enabled: true
    runs:
      - {engine: yade, setup: small-strip40, rate: [0.1, 1.0, 2.4], variant: [reference, ft x1.5, Gt x1.5]}
      - {engine: yade, setup: small-strip40, rate: [0.1, 1.0, 2.4], variant: elastic, options: {u-end: 2.4e-4}}
      # lattice_ref's steps at 1.0 and 2.4 m/s only: at 0.1 m/s its coarse steps cost nearly as much
      # as the study's (134 s at x4, 144 s at x16, 196 s at x1 on 2026-12-22: a linear solve costs
      # more the longer the step), 0.22 of the quick study's 0.88 core hours for its eight runs there
      - {engine: lattice_ref, setup: [small-dt4, small-dt16-g0.6], rate: [1.0, 2.4],
         variant: [reference, ft x1.5, Gt x1.5]}
      - {engine: lattice_ref, setup: [small-dt4, small-dt16-g0.6], rate: [1.0, 2.4], variant: elastic,
         options: {u-end: 2.4e-4}}

calibrations:
  winkler:
    engine: yade
    setup: panel
    l_min: 0.04
    seed: 1
    rate: 0.25e-3
    options: {u-end: 0.6e-3, stop-dissipation: null}
    ft0: 1.2e6
    l_t_bounds: [0.3, 3.0]         # facets up to about 90 mm at 40 mm: l_s = 0.42 l_t must exceed them
    lambda_bounds: [0.75, 4.0]
    xatol: 0.05
    maxiter: 6
    work_displacement: 0.45e-3
    experiment: winkler-series-A
