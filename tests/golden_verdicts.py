"""The expected verdict of every claim of the reduced reproduction, with its measured figures.

``GOLDEN[key] = (verdict, figures)``: ``key`` is the claim's id, with its reading of the cost
for Figs. 8/9 (``@R0`` eq. (12) as printed, ``@R1`` eq. (11)'s R = 1); ``figures`` are the
numbers of the claim's "ours" text in order, compared within ``FIGURE_TOLERANCE``; None
where they are wall times; a None verdict is a claim on wall times, which vary from machine
to machine: those are asserted on fixed times instead (``FIXED_WALL_TIME_GOLDEN``, and for
Table II the paper's own times, ``PAPER_TIMING_GOLDEN``).

A new claim needs its entry here: the test says which and what was measured.
"""

FIGURE_TOLERANCE = dict(rel=0.01, abs=1e-6)
"""1 % of each figure (or 1e-6 absolute, for round-off figures such as 1.8e-10 m)."""

GOLDEN = {
    "F8-lane@R0": ("holds", [95.0, 0.01, 0.63, 1.0, 0.63, 100.0, 0.63, 10000.0, 0.63, 0.44]),
    "F8-100-10000@R0": ("not shown", [1.8e-10]),
    "F8-q1-behind@R0": ("not shown", [100.0, 1.0, -4.4e-15, 4.8e-14]),
    "F8-no-impact@R0": ("not shown", [95.0, 1.0, 1.6e-10, 0.01, 1.0, 100.0, 10000.0]),
    "F8-small-slower@R0": ("not shown", [95.0, 0.01, 0.63, 1.0, 0.63, 100.0, 0.63, 10000.0, 0.63]),
    "F8-large-oscillatory@R0": ("not shown", [10000.0, 0.363, 1.0, 0.363]),
    "F8-q1-optimal@R0": ("not shown", [0.01, 1.502, 1.0, 1.502, 100.0, 1.502, 10000.0, 1.502]),
    "PID-similar-speed@R0": ("holds", [95.0, 0.44, 0.63, 1.43]),
    "PID-faster-start@R0": ("holds", [50.0, 0.27, 0.27, 95.0, 0.44, 0.63, 0.25]),
    "PID-overshoot@R0": ("holds", [0.207, 0.029]),
    "PID-acceptable@R0": ("holds", [7.71]),
    "lane-in-1s@R0": ("holds", [1.02, 0.72, 95.0, 0.44, 0.63]),
    "PID-cheap@R0": (None, None),  # wall times: see FIXED_WALL_TIME_GOLDEN
    "F8-lane@R1": ("holds", [95.0, 0.01, 0.83, 1.0, 0.63, 100.0, 0.63, 10000.0, 0.63, 0.44]),
    "F8-100-10000@R1": ("holds", [0.0049]),
    "F8-q1-behind@R1": ("holds", [100.0, 1.0, 0.021, 0.063]),
    "F8-no-impact@R1": ("holds", [95.0, 1.32, 0.036, 0.01, 1.0, 100.0, 10000.0]),
    "F8-small-slower@R1": ("holds", [95.0, 0.01, 0.83, 1.0, 0.63, 100.0, 0.63, 10000.0, 0.63]),
    "F8-large-oscillatory@R1": ("holds", [10000.0, 0.363, 1.0, 0.0]),
    "F8-q1-optimal@R1": ("differs", [0.01, 1.972, 1.0, 1.514, 100.0, 1.501, 10000.0, 1.502]),
    "PID-similar-speed@R1": ("holds", [95.0, 0.44, 0.63, 1.43]),
    "PID-faster-start@R1": ("holds", [50.0, 0.27, 0.27, 95.0, 0.44, 0.63, 0.28]),
    "PID-overshoot@R1": ("holds", [0.207, 0.0]),
    "PID-acceptable@R1": ("holds", [7.71]),
    "lane-in-1s@R1": ("holds", [1.02, 0.77, 95.0, 0.44, 0.63]),
    "PID-cheap@R1": (None, None),  # wall times: see FIXED_WALL_TIME_GOLDEN
    "F9-lane@R0": ("artefact of the window",
                   [95.0, 10.0, 0.1, 0.63, 4.0, 0.5, 0.44, 4.0, 0.5, 95.0, 1.56, 4.0]),
    "F9-faster@R0": ("holds", [95.0, 0.1, 0.63, 0.5]),
    "F9-cost@R0": (None, None),  # wall times: see FIXED_WALL_TIME_GOLDEN
    "F9-large-T@R0": ("holds", [0.1, 0.363, 8.0, 0.5, 1.88, 2.0]),
    "F9-same-distance@R0": ("paper inconsistent", [10.0, 0.1, 1.0, 4.0, 0.5, 2.0]),
    "F9-lane@R1": ("artefact of the window",
                   [95.0, 10.0, 0.1, 0.63, 4.0, 0.5, 0.44, 4.0, 0.5, 95.0, 1.56, 4.0]),
    "F9-faster@R1": ("holds", [95.0, 0.1, 0.63, 0.5]),
    "F9-cost@R1": (None, None),  # wall times: see FIXED_WALL_TIME_GOLDEN
    "F9-large-T@R1": ("holds", [0.1, 0.0, 0.0, 0.5, 1.87, 2.0]),
    "F9-same-distance@R1": ("paper inconsistent", [10.0, 0.1, 1.0, 4.0, 0.5, 2.0]),
    "F10-all-work": ("holds", [2.77, 1.53, 2.7, 2.69, 1.55, 2.67, 2.77, 1.53, 2.7, 2.77, 1.53, 2.83]),
    "F10-mi-straight": ("holds", [0.0]),
    "F10-some-oscillation": ("holds", [4.63, 17.0, 4.63, 17.0]),
    "F10-sloped-less": ("differs", [4.63, 4.63, 0.13]),
    "F10-elliptical-least": ("holds", [4.63, 17.0, 2.9, 4.0, 4.63, 17.0, 4.63, 17.0]),
    "F10-rate-limit": ("not checked", []),
    "F10-theta-limit": ("not checked", []),
    "F10-limits-slower": ("not checked", []),
    # The x_s sensitivity (eq. (1) in km/h or m/s; start gap 50 or 100 m).
    "XS-commence": ("holds", [88.1, 58.3, 34.3, 4.5, 53.8, 88.1, 58.3, 34.3, 4.5, 53.8, 53.8]),
    "XS-mps-fig10": ("holds", [5.6e-09, 3.64, 3.64, 12.0, 2.66, 3.64, 3.64, 2.58, 3.64, 2.66]),
    "XS-gap100-fig10": ("holds", [0.0, 1.9, 1.9, 9.0, 1.68, 1.9, 1.9, 0.27, 1.9, 1.68]),
    "XS-mps-gap100-fig10": ("differs", [5.6e-09, 3.64, 3.64, 13.0, 2.75, 3.64, 3.64, 3.33, 3.64,
                                        2.75]),
    # Table II: wall times; the verdicts are asserted on the paper's times instead (below).
    "T2-real-time": (None, None),
    "T2-elliptical-10x": (None, None),
    "T2-qp-fastest": (None, None),
    "T2-elliptical-slowest": (None, None),
    "T2-straight-sloped": (None, None),
    # Table II with the CasADi solvers: wall times too (their verdicts on the robust orderings,
    # bonmin far above ipopt, are asserted in test_reproduce.py's tools test).
    "T2-real-time-tools": (None, None),
    "T2-elliptical-10x-tools": (None, None),
    "T2-qp-fastest-tools": (None, None),
    "T2-elliptical-slowest-tools": (None, None),
    "T2-straight-sloped-tools": (None, None),
    "conclusion-sloped": (None, None),
}

FIXED_WALL_TIME_GOLDEN = {
    # The wall-time claims of Figs. 8/9 judged on fixed per-call times (the MPC 100 us, the PID
    # 1 us a call), so that their logic is checked without the machine's noise.
    "PID-cheap@R0": "holds", "PID-cheap@R1": "holds", "F9-cost@R0": "holds", "F9-cost@R1": "holds",
}

PAPER_TIMING_GOLDEN = {
    # Table II's own times make its own statements hold, except that they are all below 12 s
    # but the elliptical one: T2-real-time holds on them too.
    "T2-real-time": "holds",
    "T2-elliptical-10x": "holds",
    "T2-qp-fastest": "holds",
    "T2-elliptical-slowest": "holds",
    "T2-straight-sloped": "holds",
    # The sloped edge's excess variation ties the straight edge's (4.63 m each in the reduced
    # runs): a tie is "not shown", never "holds".
    "conclusion-sloped": "not shown",
    # The CasADi rows are not part of this evidence.
    "T2-real-time-tools": "not checked",
    "T2-elliptical-10x-tools": "not checked",
    "T2-qp-fastest-tools": "not checked",
    "T2-elliptical-slowest-tools": "not checked",
    "T2-straight-sloped-tools": "not checked",
}

PAPER_TIMING_TOOLS_GOLDEN = {
    # The CasADi family's claims judged with the paper's times as that family's rows too: the
    # same verdicts as Table II's own (their logic checked without the machine's noise).
    "T2-real-time-tools": "holds",
    "T2-elliptical-10x-tools": "holds",
    "T2-qp-fastest-tools": "holds",
    "T2-elliptical-slowest-tools": "holds",
    "T2-straight-sloped-tools": "holds",
    "conclusion-sloped": "not shown",
}
