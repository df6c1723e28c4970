import matplotlib

matplotlib.use("Agg")

# Property tests are part of CI: run them derandomized (a fixed example sequence, so a run is
# reproducible) and without the example database (nothing written to the working tree).
from hypothesis import settings

settings.register_profile("nlservo", derandomize=True, database=None, print_blob=True)
settings.load_profile("nlservo")


def pytest_collection_modifyitems(items):
    # The notebooks (tests/test_notebooks.py, one xdist group) are the longest part: under
    # `make test`'s `-n 2 --dist loadgroup --no-loadscope-reorder` one worker starts them first
    # (two kernels) while the other takes the rest, test by test, and both share the tail.
    items.sort(key=lambda item: "test_notebooks.py" not in item.nodeid)
