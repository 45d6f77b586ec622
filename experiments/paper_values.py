"""The values the paper prints, stored as data (Seriani, "A New Mechanism for Soft Landing in
Robotic Space Exploration").

Everything in this module is *the paper's*, copied from its tables and text as printed,
including its inconsistencies (see :mod:`experiments.reproduce` and its report for the checks).
Nothing here is computed by the model. Percentages are stored as fractions (44.692 % -> 0.44692).
"""

from __future__ import annotations

__all__ = [
    "TABLE2_FIXED",
    "TABLE2_OPTIMISED",
    "TABLE2_CHARACTERISTICS",
    "TABLE3",
    "TABLE4",
    "TABLE4_THEORETICAL_BEST",
    "TABLE5",
    "TABLE5_POINTS",
    "TEXT_CLAIMS",
    "LEG_MASS_REF_KG",
]

#: Table 2, "Parameter (Fixed)": name -> (value, unit as printed).
TABLE2_FIXED: dict[str, tuple[float, str]] = {
    "F_max": (220.0, "N"),
    "k": (14_700.0, "N/m"),
    "phi": (-20.0, "deg"),
    "g": (9.81, "m/s^2"),
    "H": (0.500, "m"),
    "c": (0.010, "Ns/m"),  # printed unit; a hinge damping is N m s/rad
    "c_gd": (0.400, "Nms"),  # printed unit; a ground damping is N s/m
    "k_gd": (4000.0, "N/m"),
    "mu_gd": (0.0, "-"),
}

#: Table 2, "Parameter (Optimized)": the result of the genetic optimisation of Eqs 31-33.
TABLE2_OPTIMISED: dict[str, tuple[float, str]] = {
    "r": (0.0500, "m"),
    "r1": (0.0032, "m"),
    "m": (0.9000, "kg"),
    "w": (0.0200, "m"),
    "s": (0.2527, "m"),
    "Y_d": (0.1300, "m"),
}

#: Table 2, "Characteristics" of the reference design.
TABLE2_CHARACTERISTICS: dict[str, tuple[float, str]] = {
    "E_d": (1.4715, "J"),
    "M_0": (2.3022, "N m"),
    "F_y": (11.317, "N"),
    "eta_E": (0.44692, "-"),
    "eta_E_eff": (0.99992, "-"),
    "D": (0.5744, "m"),
    "peak_deceleration": (34.1288, "m/s^2"),
}

#: Table 3: which design parameter each configuration fits as lambda_1 and lambda_2.
TABLE3: dict[str, dict[str, object]] = {
    "linear": {"lambda1": "k_p", "lambda2": "D", "other": {"M_0": 0.0}},
    "preloaded-zero-stiffness": {"lambda1": "M_0", "lambda2": "D", "other": {"k_p": 0.0}},
    "preloaded": {"lambda1": "k_p", "lambda2": "D", "other": {"M_0": 1.0}},
}

#: The leg mass of the reference design, m_l,ref (caption of Figure 12) [kg].
LEG_MASS_REF_KG = 0.02

#: Table 4, one dict per printed row, in the printed order. ``eps_*`` are the printed
#: percentages as fractions, signed as printed; ``eps_vs`` says what they are relative to
#: ("reference": the VRD row of the same damping; "theoretical": the theoretical best, the
#: values printed in parentheses).
TABLE4: list[dict[str, object]] = [
    {"key": "linear-damped", "label": "Linear no-preload", "spring_model": "linear",
     "damped": True, "leg_mass_factor": 1.0, "lambda1_name": "k_p", "lambda1": 6.59,
     "lambda2_name": "D", "lambda2": 0.4801, "peak_deceleration": 59.80, "eps_peak": 0.5863,
     "eta_E_eff": 0.5588, "eps_eta": -0.2054, "eps_vs": "reference"},
    {"key": "zero-stiffness-damped", "label": "Linear prel. (k_p = 0)",
     "spring_model": "preloaded-zero-stiffness", "damped": True, "leg_mass_factor": 1.0,
     "lambda1_name": "M_0", "lambda1": 2.27, "lambda2_name": "D", "lambda2": 0.4827,
     "peak_deceleration": 50.27, "eps_peak": 0.3335, "eta_E_eff": 0.4676, "eps_eta": -0.3351,
     "eps_vs": "reference"},
    {"key": "preloaded-damped", "label": "Linear preloaded", "spring_model": "preloaded",
     "damped": True, "leg_mass_factor": 1.0, "lambda1_name": "k_p", "lambda1": 3.64,
     "lambda2_name": "D", "lambda2": 0.4803, "peak_deceleration": 44.59, "eps_peak": 0.1828,
     "eta_E_eff": 0.6473, "eps_eta": -0.0792, "eps_vs": "reference"},
    {"key": "vrd-damped", "label": "VRD system (ref.)", "spring_model": "vrd", "damped": True,
     "leg_mass_factor": 1.0, "lambda1_name": "M_0", "lambda1": 2.47, "lambda2_name": "D",
     "lambda2": 0.4808, "peak_deceleration": 37.70, "eps_peak": 0.2880, "eta_E_eff": 0.7033,
     "eps_eta": -0.2967, "eps_vs": "theoretical"},
    {"key": "linear-undamped", "label": "Linear no-preload", "spring_model": "linear",
     "damped": False, "leg_mass_factor": 1.0, "lambda1_name": "k_p", "lambda1": 6.59,
     "lambda2_name": "D", "lambda2": 0.4801, "peak_deceleration": 130.07, "eps_peak": 1.4277,
     "eta_E_eff": 0.2932, "eps_eta": -0.5252, "eps_vs": "reference"},
    {"key": "zero-stiffness-undamped", "label": "Linear prel. (k_p = 0)",
     "spring_model": "preloaded-zero-stiffness", "damped": False, "leg_mass_factor": 1.0,
     "lambda1_name": "M_0", "lambda1": 2.27, "lambda2_name": "D", "lambda2": 0.4827,
     "peak_deceleration": 67.28, "eps_peak": 0.2556, "eta_E_eff": 0.4427, "eps_eta": -0.2832,
     "eps_vs": "reference"},
    {"key": "preloaded-undamped", "label": "Linear preloaded", "spring_model": "preloaded",
     "damped": False, "leg_mass_factor": 1.0, "lambda1_name": "k_p", "lambda1": 3.64,
     "lambda2_name": "D", "lambda2": 0.4803, "peak_deceleration": 100.40, "eps_peak": 0.8739,
     "eta_E_eff": 0.3653, "eps_eta": -0.4085, "eps_vs": "reference"},
    # printed as "k_p = 2.47" although the damped VRD row calls the same value M_0
    {"key": "vrd-undamped", "label": "VRD system (ref.)", "spring_model": "vrd", "damped": False,
     "leg_mass_factor": 1.0, "lambda1_name": "k_p", "lambda1": 2.47, "lambda2_name": "D",
     "lambda2": 0.4808, "peak_deceleration": 53.58, "eps_peak": 0.8305, "eta_E_eff": 0.6176,
     "eps_eta": -0.3824, "eps_vs": "theoretical"},
    {"key": "vrd-leg-0.5", "label": "VRD (m_l = 0.5 m_l,ref)", "spring_model": "vrd",
     "damped": True, "leg_mass_factor": 0.5, "lambda1_name": "M_0", "lambda1": 2.50,
     "lambda2_name": "D", "lambda2": 0.4739, "peak_deceleration": 31.09, "eps_peak": 0.0729,
     "eta_E_eff": 0.8973, "eps_eta": -0.1144, "eps_vs": "theoretical"},
    {"key": "vrd-leg-0.2", "label": "VRD (m_l = 0.2 m_l,ref)", "spring_model": "vrd",
     "damped": True, "leg_mass_factor": 0.2, "lambda1_name": "M_0", "lambda1": 2.53,
     "lambda2_name": "D", "lambda2": 0.4859, "peak_deceleration": 29.67, "eps_peak": 0.0245,
     "eta_E_eff": 0.9505, "eps_eta": -0.0521, "eps_vs": "theoretical"},
    {"key": "vrd-leg-0.1", "label": "VRD (m_l = 0.1 m_l,ref)", "spring_model": "vrd",
     "damped": True, "leg_mass_factor": 0.1, "lambda1_name": "M_0", "lambda1": 2.53,
     "lambda2_name": "D", "lambda2": 0.4895, "peak_deceleration": 29.31, "eps_peak": 0.0145,
     "eta_E_eff": 0.9665, "eps_eta": -0.0346, "eps_vs": "theoretical"},
]

#: Table 4, the last row ("Theoretical best", printed as undamped).
TABLE4_THEORETICAL_BEST: dict[str, object] = {
    "key": "theoretical-best", "label": "Theoretical best", "damped": False,
    "peak_deceleration": 29.27, "eta_E_eff": 1.0,
}

#: Table 5: domain and discretisation of the parameter maps of Figure 11 (min, max, increment).
TABLE5: dict[str, tuple[float, float, float]] = {
    "lander_mass_kg": (0.47, 1.88, 0.0047),
    "gravity_m_s2": (0.98, 11.77, 0.1090),
    "ground_stiffness_N_per_m": (2000.0, 8000.0, 60.6061),
    "ground_friction": (0.0, 0.60, 0.0061),
}

#: Points per Table 5 axis. Not printed: derived so that (max - min) / (points - 1), rounded as
#: printed, is the increment (m: 1.41/300 = 0.0047, g: 10.79/99 = 0.1090, k_gd: 6000/99 =
#: 60.6061, mu: 0.6/99 = 0.00606 -> 0.0061; mu would also round with 99 points, 100 is taken
#: like the other 100-point axes).
TABLE5_POINTS: dict[str, int] = {
    "lander_mass_kg": 301,
    "gravity_m_s2": 100,
    "ground_stiffness_N_per_m": 100,
    "ground_friction": 100,
}

#: Quantitative statements of the text (Sec 5 and the Discussion), as printed.
TEXT_CLAIMS: dict[str, dict[str, object]] = {
    "theoretical_best_discussion": {
        "value": 28.27, "unit": "m/s^2",
        "text": "This value is rather large compared to the theoretical optimum (28.27 ms^-2)",
    },
    "mass_effect": {
        "value": -0.80, "range": (0.48, 1.90),
        "text": "a variation of the mass from 0.48 kg to 1.90 kg produces a reduction on "
                "y_G,max of approximately 80%",
    },
    "gravity_effect": {
        "value": 0.09,
        "text": "the variation in y_G,max between the extremes is approximately 9%",
    },
    "friction_effect": {
        "value": 0.54, "range": (0.0, 0.6),
        "text": "Going from a value of mu_gd = 0 to 0.6 produces a variation of approximately "
                "54% in y_G,max",
    },
    "stiffness_effect": {
        "value": 0.20,
        "text": "a variation of 400% causes a small 20% increase of y_G,max",
    },
    "vrd_vs_theoretical": {
        "value": 0.30,
        "text": "the VRD landing system approaches the theoretical limits with a deviation of "
                "less than 30%",
    },
    "others_vs_vrd": {
        "value": (0.18, 0.60),
        "text": "the other systems underperform the VRD solution by between 18% and almost 60%",
    },
    "synthesis_step": {
        "value": 6.28e-4, "unit": "rad", "text": "delta alpha = 6.28E-4 is the discretization step",
    },
}
