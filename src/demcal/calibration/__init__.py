"""The calibration campaign: the paper's whole chain (material properties, particle-wall
sweeps and inverses, steepest ascent, CCD, ANOVA, optimisation, verification) on a run
store that makes it resumable, through a serial, process-pool or Dask executor."""

from demcal.calibration.campaign import Campaign, CampaignError
from demcal.calibration.config import CampaignConfig, load_campaign
from demcal.calibration.executors import make_executor
from demcal.calibration.results import CampaignResult
from demcal.calibration.store import RunStore

__all__ = ["Campaign", "CampaignConfig", "CampaignError", "CampaignResult", "RunStore",
           "load_campaign", "make_executor"]
