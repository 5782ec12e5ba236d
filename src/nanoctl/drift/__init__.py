"""AFM thermal-drift measurement, prediction and continuous reconstruction (paper 2).

Public names are re-exported lazily (importing this package does not import every module):
- ``compensator``: DriftCompensator
- ``reconstruction``: sinc_reconstruct
- ``predictor``: Predictor, NNPredictor, LastValuePredictor, ConstantVelocityPredictor, KalmanCVPredictor, one_step_predictions
- ``estimate``: EstimatorParams, PAPER_PARAMS, PairResult, SequenceResult, estimate_pair, estimate_sequence, TrackerState, track
- ``phase_correlation``: BlockLayout, block_layout, BlockField, block_motion, whole_image_shift, refine_subpixel, phase_correlate_pair
- ``rejection``: reject_threshold, reject_robust
- ``gradient``: gradient_image
- ``window``: raised_cosine_window
- ``simulate``: DriftModel, drift_path, Sample, make_sample, scan, SimulatedSequence, simulate_sequence
- ``io``: Stack, load_stack, read_file
- ``correct``: correct_stack, shift_frame
"""

from nanoctl._lazy import lazy_exports

_EXPORTS = {
    "DriftCompensator": "nanoctl.drift.compensator",
    "sinc_reconstruct": "nanoctl.drift.reconstruction",
    "Predictor": "nanoctl.drift.predictor",
    "NNPredictor": "nanoctl.drift.predictor",
    "LastValuePredictor": "nanoctl.drift.predictor",
    "ConstantVelocityPredictor": "nanoctl.drift.predictor",
    "KalmanCVPredictor": "nanoctl.drift.predictor",
    "one_step_predictions": "nanoctl.drift.predictor",
    "EstimatorParams": "nanoctl.drift.estimate",
    "PAPER_PARAMS": "nanoctl.drift.estimate",
    "PairResult": "nanoctl.drift.estimate",
    "SequenceResult": "nanoctl.drift.estimate",
    "estimate_pair": "nanoctl.drift.estimate",
    "estimate_sequence": "nanoctl.drift.estimate",
    "TrackerState": "nanoctl.drift.estimate",
    "track": "nanoctl.drift.estimate",
    "BlockLayout": "nanoctl.drift.phase_correlation",
    "block_layout": "nanoctl.drift.phase_correlation",
    "BlockField": "nanoctl.drift.phase_correlation",
    "block_motion": "nanoctl.drift.phase_correlation",
    "whole_image_shift": "nanoctl.drift.phase_correlation",
    "refine_subpixel": "nanoctl.drift.phase_correlation",
    "phase_correlate_pair": "nanoctl.drift.phase_correlation",
    "reject_threshold": "nanoctl.drift.rejection",
    "reject_robust": "nanoctl.drift.rejection",
    "gradient_image": "nanoctl.drift.gradient",
    "raised_cosine_window": "nanoctl.drift.window",
    "DriftModel": "nanoctl.drift.simulate",
    "drift_path": "nanoctl.drift.simulate",
    "Sample": "nanoctl.drift.simulate",
    "make_sample": "nanoctl.drift.simulate",
    "scan": "nanoctl.drift.simulate",
    "SimulatedSequence": "nanoctl.drift.simulate",
    "simulate_sequence": "nanoctl.drift.simulate",
    "Stack": "nanoctl.drift.io",
    "load_stack": "nanoctl.drift.io",
    "read_file": "nanoctl.drift.io",
    "correct_stack": "nanoctl.drift.correct",
    "shift_frame": "nanoctl.drift.correct",
}

__all__, __getattr__ = lazy_exports(__name__, _EXPORTS)
