image: truncated.pgm
resolution: fast
origin: [0, 0, 0]
