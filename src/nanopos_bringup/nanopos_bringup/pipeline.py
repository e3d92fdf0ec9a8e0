"""The graph of one axis run in one process, with the lockstep semantics of the nodes.

Block k is computed, the estimator answers it, the controller answers a converged answer, and
an accepted tuning is applied by the rig at the start of block k + 1: the one-block hand-over
of lockstep pacing. The same pure objects as the nodes do the work (``SampleLoop``,
``BlockEstimator``, ``Retuner``), so a lockstep recording and this pipeline give the same
numbers; scripts use it for sweeps over seeds and plants.
"""
from __future__ import annotations

import dataclasses

import numpy as np

import math

from nanopos_controller.controller_settings import controller_settings
from nanopos_controller.retune import RigContext, tuning_rule
from nanopos_estimator.blocks import Answer, BlockEstimator
from nanopos_estimator.estimator_settings import estimator_settings
from nanopos_plant.rig_settings import build_loop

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
    plant_changes: list      # nanopos_plant.sample_loop.PlantChange


def _run(loop, rig, before_block=None) -> PipelineRun:
    blocks = []
    for k in range(rig.total_blocks):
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
                    scheme: str | None = None) -> PipelineRun:
    """The axis with the law tuned from the true first mode all run, retuned at the block in
    which each plant change happens (exactly at the change when it falls on a block boundary):
    the reference loop of seed 000, Table III."""
    rig = scenario.rigs[namespace]
    scheme = scheme or rig.values["scheme"]
    rule = tuning_rule(scheme)
    context = RigContext(sample_time_s=rig.sample_time_s, dac_min_v=rig.daq.dac.min_v,
                         dac_max_v=rig.daq.dac.max_v,
                         reconstruction_cutoff_hz=rig.daq.reconstruction_cutoff_hz,
                         anti_aliasing_cutoff_hz=rig.daq.anti_aliasing_cutoff_hz)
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

    return _run(loop, rig, retune)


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
    blocks, answers, tunings = [], [], []
    for _ in range(rig.total_blocks):
        block = loop.run_block(rig.block_size)
        blocks.append(block)
        if estimator is None:
            continue
        answer: Answer = estimator.answer(block.index, block.first_sample, loop.sample_time_s,
                                          block.mode, block.actuator_v, block.sensor_v)
        answers.append(answer)
        if retuner is not None and answer.converged:
            decision = retuner.answer(answer.omega_n_rad_s, answer.zeta, answer.sigma,
                                      answer.end_time_s)
            tunings.append((block.index, decision))
            if decision.accepted:
                loop.request_tuning(retuner.scheme, decision.values)
    return PipelineRun(loop.sample_time_s,
                       np.concatenate([b.reference for b in blocks]),
                       np.concatenate([b.actuator_v for b in blocks]),
                       np.concatenate([b.sensor_v for b in blocks]),
                       answers, tunings, list(loop.plant_changes))
