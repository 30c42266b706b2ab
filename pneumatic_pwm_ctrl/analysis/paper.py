"""
The paper's reported numbers (Hodgson et al., Tables VI-X and Sec. V), for comparison.

Values are copied from the paper's text (Tables VI-X, Sec. V); docs/EXPERIMENTS.md
lists them per experiment.  Figures 9-13 and 15 carry no numbers in the text beyond
the statements quoted in ``FIGURE_STATEMENTS``.

Note on Table VI: its "RMS (%)" column (1.6 / 1.5 / 1.6 / 1.6 %) does not match its mm
column for a 40 mm step (6.3 mm / 40 mm = 15.8 %); the mm values are used.
"""

CONTROLLERS = ('SC3', 'SC7', 'MBC3', 'MBC7')

TABLE_VI = {  # E1, 4 cm steps: RMS (mm), RMS (%) as printed, TNSS (Hz)
    'SC3': {'rms_mm': 6.3, 'rms_percent': 1.6, 'tnss_hz': 149},
    'SC7': {'rms_mm': 6.2, 'rms_percent': 1.5, 'tnss_hz': 70},
    'MBC3': {'rms_mm': 6.4, 'rms_percent': 1.6, 'tnss_hz': 46},
    'MBC7': {'rms_mm': 6.4, 'rms_percent': 1.6, 'tnss_hz': 38},
}
TABLE_VII = {  # E2 steady state
    'SC3': {'steady_rms_mm': 0.4, 'steady_mean_abs_mm': 0.3, 'steady_oscillation_mm': 2.5,
            'steady_tnss_hz': 148},
    'SC7': {'steady_rms_mm': 0.3, 'steady_mean_abs_mm': 0.2, 'steady_oscillation_mm': 1.7,
            'steady_tnss_hz': 57},
    'MBC3': {'steady_rms_mm': 0.8, 'steady_mean_abs_mm': 0.5, 'steady_oscillation_mm': 5.1,
             'steady_tnss_hz': 43},
    'MBC7': {'steady_rms_mm': 0.7, 'steady_mean_abs_mm': 0.5, 'steady_oscillation_mm': 5.3,
             'steady_tnss_hz': 31},
}
TABLE_VIII = {  # E2 transients
    'SC3': {'transient_overshoot_mm': 1.1, 'transient_tnss_hz': 254},
    'SC7': {'transient_overshoot_mm': 2.7, 'transient_tnss_hz': 188},
    'MBC3': {'transient_overshoot_mm': 1.4, 'transient_tnss_hz': 229},
    'MBC7': {'transient_overshoot_mm': 2.3, 'transient_tnss_hz': 189},
}
TABLE_IX = {  # E3, largest steps
    'SC3': {'rms_mm': 12.6, 'rms_percent': 17.7, 'tnss_hz': 259},
    'SC7': {'rms_mm': 11.9, 'rms_percent': 16.8, 'tnss_hz': 92},
    'MBC3': {'rms_mm': 12.0, 'rms_percent': 16.9, 'tnss_hz': 42},
    'MBC7': {'rms_mm': 11.8, 'rms_percent': 16.6, 'tnss_hz': 25},
}
TABLE_X = {  # E4, RMS (mm) by real mass, model mass 1.4 kg
    'MBC3': {0.9: 1.41, 1.4: 1.27, 1.9: 1.57},
    'MBC7': {0.9: 1.06, 1.4: 1.28, 1.9: 1.53},
}
E4_MASSES = (0.9, 1.4, 1.9)
#: The tables' "(%)" columns as printed (Tables VII, VIII and X; VI and IX carry theirs
#: in ``rms_percent``): shown beside the mm values, never compared.
PRINTED_PERCENT = {
    'VII': {'SC3': 2.4, 'SC7': 2.0, 'MBC3': 5.4, 'MBC7': 4.4},        # steady RMS
    'VIII': {'SC3': 7.4, 'SC7': 18, 'MBC3': 9.6, 'MBC7': 15},         # mean overshoot
    'X': {'MBC3': {0.9: 1.99, 1.4: 1.76, 1.9: 2.22},
          'MBC7': {0.9: 1.49, 1.4: 1.80, 1.9: 2.16}},
}
E7_SWITCHES = {'MBC3': 4792, 'MBC7': 3782}
E7_RMS_REDUCTION = 0.11

FIGURE_STATEMENTS = {
    'E5': 'Fig. 10: "for both the 3-mode and the 7-mode systems, increasing the input '
          'frequency increases the RMS tracking error ... for the latter [7-mode] there are '
          'notable decreases in both the tracking error and the switching activity."',
    'E6': 'Figs. 11-12: "tracking error was not significantly increased as a result of '
          'attaching the weights, and valve switching activity was increased only '
          'marginally."',
    'E7': 'Fig. 15: "an 11% improvement in the RMS error of position tracking error with the '
          '7-mode based control"; "a total of 4792 switches [3-mode] ... 3782 switches '
          '[7-mode]" (a 21 % reduction).',
}
