"""Music: loading audio, the 438-d features at the motion frame rate, beats and tempo."""
