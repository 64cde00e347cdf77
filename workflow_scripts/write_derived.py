"""Write the text derived from the code's tables (realscale.derived); --check only reports."""

import sys
from pathlib import Path

from realscale.derived import stale_files

if __name__ == "__main__":
    check = "--check" in sys.argv[1:]
    stale = stale_files(Path(__file__).resolve().parents[1], write=not check)
    for path in stale:
        print(f"{'stale' if check else 'written'}: {path}")
    sys.exit(1 if check and stale else 0)
