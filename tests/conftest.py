import sys
from pathlib import Path

# test helpers (e.g. ltl_lasso) live next to the tests
sys.path.insert(0, str(Path(__file__).parent))
