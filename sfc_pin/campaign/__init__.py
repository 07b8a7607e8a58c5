"""Robustness campaigns: paired Monte Carlo over robots, controllers and imperfections.

A campaign file (:mod:`~sfc_pin.campaign.spec`) names robots, controllers and the factors to
vary; :mod:`~sfc_pin.campaign.design` draws each sample's factors from (seed, robot, sample)
only; :mod:`~sfc_pin.campaign.run` turns one run into one row (a
:class:`~sfc_pin.campaign.row.CampaignRow`, with its one text form);
:mod:`~sfc_pin.campaign.store` appends the rows to ``runs.csv`` and resumes;
:mod:`~sfc_pin.campaign.engines` runs them on a process pool or a Dask cluster;
:mod:`~sfc_pin.campaign.summary` writes ``summary.json`` and the figures;
:mod:`~sfc_pin.campaign.folder` does all of it into a folder from Python
(:func:`run_campaign_folder`); :mod:`sfc_pin.app.commands.campaign` is ``sfc-pin campaign``.
"""

from __future__ import annotations

from sfc_pin.campaign.folder import CampaignOutcome, run_campaign_folder
from sfc_pin.campaign.spec import CampaignSpec, load_campaign, parse_campaign

__all__ = ["CampaignOutcome", "CampaignSpec", "load_campaign", "parse_campaign",
           "run_campaign_folder"]
