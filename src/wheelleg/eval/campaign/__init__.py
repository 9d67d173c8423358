"""Robustness campaigns: one scenario run N times, each trial with randomly drawn model
errors, sensor imperfections and pushes, on a local process pool or on Ray.

A randomization spec (YAML, validated like the scenarios, its ranges derived from the
scenario schema: `spec`) gives a range for each perturbation key; each trial draws from
it with a generator seeded from the campaign seed and the trial's index (`draw`), so a
campaign is reproducible. Each trial's full resolved scenario is written as
`OUT/trials/<k>/<scenario>.yaml`, a file the normal loader reads: `wheelleg run` on it
reproduces the trial exactly. The trials run on a process pool or on Ray (`workers`);
their table, statistics (`stats`) and a report page with its figures (`report`) are
written into the campaign folder (`run`). The documentation of the spec and of the
outputs is docs/campaigns.md.
"""

from wheelleg.eval.campaign.draw import (
    InvalidDraw,
    Trial,
    draw_scenario,
    make_trials,
    trial_seeds,
)
from wheelleg.eval.campaign.run import CampaignResult, run_campaign
from wheelleg.eval.campaign.spec import (
    DEFAULT_SPEC_YAML,
    CampaignError,
    PerturbationSpec,
    PushSpec,
    RandomizationSpec,
    SensorSpec,
    default_spec,
    load_spec,
)
from wheelleg.eval.campaign.stats import wilson_interval
from wheelleg.eval.campaign.workers import pin_blas, run_trial, run_trial_shipped

__all__ = [
    "DEFAULT_SPEC_YAML", "CampaignError", "CampaignResult", "InvalidDraw", "PerturbationSpec",
    "PushSpec", "RandomizationSpec", "SensorSpec", "Trial", "default_spec", "draw_scenario",
    "load_spec", "make_trials", "pin_blas", "run_campaign", "run_trial", "run_trial_shipped",
    "trial_seeds", "wilson_interval",
]
