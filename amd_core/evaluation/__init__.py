"""Evaluation of text-to-motion checkpoints: the T2M protocol, compound motion, seams, durations.

  metrics          FID, R-precision, MultiModal distance, Diversity, MultiModality, intervals
  seams            jerk around seams, foot skating, ground penetration
  stride           whether the legs stride with the travel (the root travel planted feet imply)
  evaluator_model  the contrastive text and motion encoders the metrics are computed in
  train_evaluator  trains and saves that evaluator on a HumanML3D-format dataset
  dataset          test clips and pairs of a HumanML3D-format folder, as raw features
  sampling         many segments (and the Fill baseline) generated in batches
  protocol         single segments of a checkpoint and of the real motion, scored alike
  compound         AMD against the Joint, Interpolation and Fill baselines on held-out pairs
  duration_cv      four-fold cross-validation of the duration predictor
  report           markdown tables and PNG plots of all of the above
  pipeline         what `amd eval` runs, in order
"""
