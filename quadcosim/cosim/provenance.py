"""Where a result comes from: date (UTC), git commit and whether the tree was dirty, each FMU's identity, the
platform, Python and the command line; recorded in every metrics.json and study report."""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import platform
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from ..fmus.catalog import ROOT

_GIT_ENV = "QUADCOSIM_GIT_STATE"  # the state found by this process, for the processes it starts (JSON, with its root)


def git_state(root: Path = ROOT) -> dict:
    """{"commit": hash or None, "dirty": bool or None} of the source tree (None where git or the repository is absent).

    One `git status` per command: the answer is kept for this process and handed to the processes it starts (the
    study's runs, a sweep's workers) through the environment, so that none of them asks again."""
    known = os.environ.get(_GIT_ENV)
    if known:
        try:
            state = json.loads(known)
            if state.get("root") == str(root):
                return {"commit": state["commit"], "dirty": state["dirty"]}
        except (ValueError, KeyError, AttributeError):
            pass
    try:
        res = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain=v2", "--branch", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        res = None
    commit = dirty = None
    if res is not None and res.returncode == 0:
        lines = res.stdout.splitlines()
        oid = next((ln.split()[2] for ln in lines if ln.startswith("# branch.oid ")), None)
        commit = oid if oid and oid != "(initial)" else None
        dirty = any(not ln.startswith("#") for ln in lines if ln.strip())
    os.environ[_GIT_ENV] = json.dumps({"root": str(root), "commit": commit, "dirty": dirty})
    return {"commit": commit, "dirty": dirty if commit is not None else None}


def fmu_identity(path: Path) -> dict:
    """An FMU's identity: file, sha256, modelName, GUID, version, generation tool and implementation (python or native)."""
    path = Path(path)
    out: dict = {"file": str(path)}
    try:
        data = path.read_bytes()
        out["sha256"] = hashlib.sha256(data).hexdigest()
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            root = ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as exc:
        out["error"] = f"cannot read {path}: {exc}"
        return out
    tool = root.get("generationTool") or ""
    python = tool.startswith("PythonFMU") or any(n.startswith("resources/") and n.endswith(".py") for n in names)
    out.update(
        model_name=root.get("modelName"),
        guid=root.get("guid"),
        version=root.get("version"),
        generation_tool=tool,
        implementation="python (pythonfmu)" if python else "native (C)",
    )
    return out


def provenance(fmus: dict[str, Path] | None = None, argv: list[str] | None = None) -> dict:
    """The provenance record: date_utc, git, fmus ({instance: fmu_identity}), platform, python, command_line."""
    return {
        "date_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "git": git_state(),
        "fmus": {name: fmu_identity(p) for name, p in (fmus or {}).items()},
        "platform": platform.platform(),
        "python": f"{platform.python_implementation()} {platform.python_version()}",
        "command_line": " ".join(sys.argv if argv is None else argv),
    }
