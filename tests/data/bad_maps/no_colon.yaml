image: truncated.pgm
resolution 0.05
