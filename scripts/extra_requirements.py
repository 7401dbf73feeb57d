"""Print the requirements of an optional extra of pyproject.toml, one per line (for pip -r).

    python scripts/extra_requirements.py train > train-requirements.txt
"""

from __future__ import annotations

import sys
from pathlib import Path

import tomllib

doc = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
print("\n".join(doc["project"]["optional-dependencies"][sys.argv[1]]))
