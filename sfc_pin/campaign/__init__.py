"""Paired Monte Carlo campaigns over robots, controllers and imperfections (docs/campaigns.md)."""

from __future__ import annotations

from sfc_pin.campaign.folder import CampaignOutcome, run_campaign_folder
from sfc_pin.campaign.spec import CampaignSpec, load_campaign, parse_campaign

__all__ = ["CampaignOutcome", "CampaignSpec", "load_campaign", "parse_campaign",
           "run_campaign_folder"]
