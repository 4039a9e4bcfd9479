"""Shared parameter sets for the model tests."""

from fmu_driver.model import DriverParams, DrivingTask, PilotTask, SingleTrack

PILOT = DriverParams(q_delta=0.05, V_e=2e-3, V_omega=5e-3, W=2e-3, tau_vi=0.23, tau_ve=0.155,
                     omega_nm=11.0, zeta_nm=0.25)
DRIVER = DriverParams(q_delta=0.5, V_e=0.02, V_omega=0.01, V_a=0.1, W=0.01, tau_vi=0.15, tau_ve=0.1,
                      omega_nm=10.0, zeta_nm=0.7)


def pilot_task(motion=True):
    return PilotTask.zaal2009a(target_scale=0.7, disturbance_scale=0.7, motion=motion)


def driving_task(preview_time=0.6):
    return DrivingTask(SingleTrack(U=22.22), preview_time=preview_time)
