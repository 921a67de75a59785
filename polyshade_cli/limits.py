"""The numeric limits of every input, and the encoders' default settings, stated once.

Below ``scene`` and ``io`` both: the scene schema gives the settings' ranges from them, the
mesh and material readers refuse or ignore values beyond them, and the image writers take
their defaults from here, so that no loader imports the scene model for a number.
"""

MAX_RESOLUTION = 16384  # largest accepted image width or height, in pixels
# Bounds that keep every intermediate finite in float32 (|x| < 3e38):
MAX_COORDINATE = 1e9  # positions, directions, translations
MAX_THREADS = 256
MAX_SAMPLES = 16  # --samples: 256 samples a pixel at most
MAX_INTENSITY = 1e6  # light and ambient colours, ka, kd, ks, attenuation coefficients
MAX_EXPONENT = 1e6  # specular exponent ns (beyond it x^ns is 0 or 1 in float32 anyway)
SCALE_RANGE = (1e-6, 1e6)  # |scale| of an object
VIEW_ANGLE_RANGE = (0.1, 179.0)  # degrees; narrower fields of view run out of depth precision
ZOOM_RANGE = (1e-3, 1e3)  # of the camera's zoom factor
MAX_TURNTABLE = 3600  # views of a turntable (a tenth of a degree apart)


PNG_COMPRESSION = 6
"""The default zlib level of PNG outputs (``--png-compression``), chosen by measurement:
benchmarks/bench.py's section on PNG compression gives each level's time and size."""


JPEG_QUALITY = 90
"""The default quality of JPEG outputs (``--quality``)."""
