"""The graph of one axis run in one process, with the lockstep semantics of the nodes.

Block k is computed, the estimator answers it, the supervisor decides the mode from block k
and estimate k, the controller answers a converged answer, and an accepted tuning and a mode
change are applied by the rig at the start of block k + 1: the one-block hand-over of lockstep
pacing. The same pure objects as the nodes do the work (``SampleLoop``,
``BlockEstimator``, ``Retuner``), so a lockstep recording and this pipeline give the same
numbers; scripts use it for sweeps over seeds and plants.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from nanopos_controller.controller_settings import controller_settings
from nanopos_controller.poedm import Poedm
from nanopos_controller.retune import RigContext, tuning_rule
from nanopos_controller.supervisor_settings import supervisor_settings
from nanopos_estimator.block_answers import Answer, BlockEstimator
from nanopos_estimator.estimator_settings import estimator_settings
from nanopos_estimator.methods import estimation_method
from nanopos_rig.rig_settings import build_loop

from .scenario import Scenario

__all__ = ["PipelineRun", "run_pipeline", "run_truth_tuned", "run_stale"]


@dataclasses.dataclass
class PipelineRun:
    sample_time_s: float
    reference: np.ndarray
    actuator_v: np.ndarray
    sensor_v: np.ndarray
    answers: list            # estimator answers, one per block
    tunings: list            # (block, Decision) for each converged answer
    plant_changes: list      # nanopos_rig.sample_loop.PlantChange
    modes: list = dataclasses.field(default_factory=list)   # (block, ModeDecision)


def _run(loop, rig, before_block=None, n_blocks: int | None = None) -> PipelineRun:
    blocks = []
    for k in range(rig.total_blocks if n_blocks is None else min(n_blocks, rig.total_blocks)):
        if before_block is not None:
            before_block(k)
        blocks.append(loop.run_block(rig.block_size))
    return PipelineRun(loop.sample_time_s, np.concatenate([b.reference for b in blocks]),
                       np.concatenate([b.actuator_v for b in blocks]),
                       np.concatenate([b.sensor_v for b in blocks]), [], [],
                       list(loop.plant_changes))


def run_stale(scenario: Scenario, namespace: str = "/x") -> PipelineRun:
    """The axis with its initial tuning kept all run (no estimator, no controller)."""
    rig = scenario.rigs[namespace]
    return _run(build_loop(rig), rig)


def run_truth_tuned(scenario: Scenario, namespace: str = "/x",
                    scheme: str | None = None, until_s: float | None = None) -> PipelineRun:
    """The axis with the law tuned from the true first mode all run, retuned at the block in
    which each plant change happens (exactly at the change when it falls on a block boundary):
    the reference loop of seed 000, Table III. ``until_s``: stop after the block that reaches
    this simulated time (default: the scenario's duration)."""
    rig = scenario.rigs[namespace]
    scheme = scheme or rig.values["scheme"]
    rule = tuning_rule(scheme)
    context = RigContext.from_rig(rig.values)
    loop = build_loop(rig)
    mode = rig.plant.modes[0]
    loop.request_tuning(scheme, rule(mode.omega_n_rad_s, mode.zeta, mode.sigma, context))
    schedule = {}
    plant = rig.plant
    for event in rig.events:
        plant = event.apply(plant)
        sample = int(math.ceil(event.time_s / rig.sample_time_s - 1e-9))
        schedule[sample // rig.block_size] = plant.modes[0]

    def retune(block_index):
        if block_index in schedule:
            m = schedule[block_index]
            loop.request_tuning(scheme, rule(m.omega_n_rad_s, m.zeta, m.sigma, context))

    n_blocks = None if until_s is None else \
        int(math.ceil(until_s / (rig.sample_time_s * rig.block_size) - 1e-9))
    return _run(loop, rig, retune, n_blocks)


def run_pipeline(scenario: Scenario, namespace: str = "/x") -> PipelineRun:
    """Run the axis ``namespace`` of ``scenario`` to its duration, in process."""
    rig = scenario.rigs[namespace]
    loop = build_loop(rig)
    nodes = {n.name: n for n in scenario.nodes if n.namespace == namespace}
    estimator = None
    if "estimator" in nodes:
        estimator = BlockEstimator(*estimator_settings(nodes["estimator"].parameters))
    retuner = (controller_settings(nodes["controller"].parameters).configure()
               if "controller" in nodes else None)
    supervisor = None
    if "supervisor" in nodes:
        poedm_settings, _ = supervisor_settings(nodes["supervisor"].parameters)
        supervisor = Poedm(poedm_settings)
    blocks, answers, tunings, modes = [], [], [], []
    for _ in range(rig.total_blocks):
        block = loop.run_block(rig.block_size)
        blocks.append(block)
        answer: Answer | None = None
        if estimator is not None:
            answer = estimator.answer(block.index, block.first_sample, loop.sample_time_s,
                                      block.mode, block.actuator_v, block.sensor_v)
            answers.append(answer)
        if supervisor is not None:
            supervisor.observe_block(block.reference, block.sensor_v)
            if answer is not None:
                supervisor.observe_estimate(answer.converged, answer.omega_n_rad_s,
                                            answer.forgetting_factor,
                                            has_forgetting=estimation_method(
                                                estimator.method
                                            ).identification_by_forgetting_factor)
            end_s = (block.first_sample + block.sensor_v.size) * loop.sample_time_s
            decision = supervisor.decide(end_s)
            modes.append((block.index, decision))
            if decision.mode != loop.mode:
                loop.request_mode(decision.mode, decision.identification_std_v)
        if retuner is not None and answer is not None and answer.converged:
            tuning = retuner.answer(answer.omega_n_rad_s, answer.zeta, answer.sigma,
                                    answer.end_time_s, mode=answer.mode)
            tunings.append((block.index, tuning))
            if tuning.accepted:
                loop.request_tuning(retuner.scheme, tuning.values)
    return PipelineRun(loop.sample_time_s,
                       np.concatenate([b.reference for b in blocks]),
                       np.concatenate([b.actuator_v for b in blocks]),
                       np.concatenate([b.sensor_v for b in blocks]),
                       answers, tunings, list(loop.plant_changes), modes)
