"""Training of the AMD denoiser and its duration predictor: config, batches, loop, DDP."""
