"""The studies by name: case builders and study functions."""

from __future__ import annotations

from collections.abc import Callable

from foilcosim.studies.attribution import attribution_cases, attribution_study
from foilcosim.studies.cases import Case
from foilcosim.studies.comparison import comparison_cases, comparison_study
from foilcosim.studies.observer_study import observer_cases, observer_study
from foilcosim.studies.perturbation import perturbation_cases, perturbation_study
from foilcosim.studies.saturation import saturation_cases, saturation_study
from foilcosim.studies.sensitivity import sensitivity_cases, sensitivity_study
from foilcosim.studies.settings import StudyOutput, StudySettings
from foilcosim.studies.tracking import tracking_cases, tracking_study

CASE_BUILDERS: dict[str, Callable[[StudySettings], list[Case]]] = {
    "observer": observer_cases,
    "comparison": comparison_cases,
    "tracking": tracking_cases,
    "saturation": saturation_cases,
    "sensitivity": sensitivity_cases,
    "attribution": attribution_cases,
    "perturbation": perturbation_cases,
}

STUDY_FUNCTIONS: dict[str, Callable[[StudySettings], StudyOutput]] = {
    "observer": observer_study,
    "comparison": comparison_study,
    "tracking": tracking_study,
    "saturation": saturation_study,
    "sensitivity": sensitivity_study,
    "attribution": attribution_study,
    "perturbation": perturbation_study,
}

