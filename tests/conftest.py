import matplotlib

matplotlib.use("Agg")

# Property tests are part of CI: run them derandomized (a fixed example sequence, so a run is
# reproducible) and without the example database (nothing written to the working tree).
from hypothesis import settings

settings.register_profile("nlservo", derandomize=True, database=None, print_blob=True)
settings.load_profile("nlservo")
