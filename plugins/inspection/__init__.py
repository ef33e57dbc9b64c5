"""The spacecraft-inspection domain: CW simulator, thrusters, run time assurance, camera with
illumination, uninspected-cluster and approach sensors, rewards and dones."""
from plugins.inspection.actuators import Thrusters
from plugins.inspection.approach import Approach, ClosestApproach
from plugins.inspection.camera import InspectionCamera
from plugins.inspection.cluster_sensor import UninspectedCluster
from plugins.inspection.dones import AllInspected, Crash, Lost
from plugins.inspection.rewards import DeltaVPenalty, ObservedPoints
from plugins.inspection.rta import InspectionRta
from plugins.inspection.simulator import CWInspectionSimulator

PLUGINS = (
    CWInspectionSimulator,
    Thrusters,
    InspectionRta,
    InspectionCamera,
    UninspectedCluster,
    Approach,
    ClosestApproach,
    ObservedPoints,
    DeltaVPenalty,
    Crash,
    Lost,
    AllInspected,
)
