"""Context inference: the CRP detector, label-given context models and task exploration."""

from dacorl.context.crp import CRPContextDetector
from dacorl.context.features import Exploration, explore
from dacorl.context.labels import OracleContexts, SingleContext

__all__ = ["CRPContextDetector", "Exploration", "OracleContexts", "SingleContext", "explore"]
