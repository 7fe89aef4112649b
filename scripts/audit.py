"""``make audit``: pip-audit of the installed venv, with the policy of docs/reliability.md.

- a known vulnerability in any installed distribution: the list, exit 1 (CI fails);
- the vulnerability service cannot be reached, or it could audit none of the packages (no
  network, a local package mirror without the JSON API): says so clearly, exit 0, unless
  ``SPINWEB_AUDIT_STRICT=1`` (then exit 2) — CI does not fail for a network it cannot control;
- otherwise: how many packages were audited and that none has a known vulnerability.

The OSV service is tried first, then PyPI's (``--vulnerability-service pypi``).
Usage: ``python scripts/audit.py [PIP_AUDIT]`` (default: pip-audit beside this python).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SERVICES = ("osv", "pypi")
TIMEOUT = 300  # s per service


def run(pip_audit: str, service: str) -> tuple[dict | None, str]:
    """pip-audit's JSON report for ``service`` (None if it produced none) and its stderr."""
    cmd = [pip_audit, "--skip-editable", "-f", "json", "--progress-spinner", "off"]
    cmd += ["--vulnerability-service", service, "--timeout", "30"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        return None, f"timed out after {TIMEOUT} s"
    try:
        return json.loads(proc.stdout), proc.stderr
    except json.JSONDecodeError:
        return None, (proc.stderr or proc.stdout).strip()[-2000:]


def main() -> int:
    default = Path(sys.executable).with_name("pip-audit")
    pip_audit = sys.argv[1] if len(sys.argv) > 1 else str(default)
    strict = os.environ.get("SPINWEB_AUDIT_STRICT") == "1"
    reasons = []
    for service in SERVICES:
        report, err = run(pip_audit, service)
        if report is None:
            reasons.append(f"{service}: no report ({err.splitlines()[-1] if err else '?'})")
            continue
        deps = report.get("dependencies", [])
        vulnerable = [d for d in deps if d.get("vulns")]
        audited = [d for d in deps if "skip_reason" not in d]
        if vulnerable:
            print(f"pip-audit ({service}): KNOWN VULNERABILITIES in {len(vulnerable)} package(s):")
            for d in vulnerable:
                for v in d["vulns"]:
                    fix = ", ".join(v.get("fix_versions") or []) or "no fix yet"
                    print(f"  {d['name']} {d['version']}: {v['id']} (fixed in: {fix})")
            return 1
        if audited:
            skipped = len(deps) - len(audited)
            print(
                f"pip-audit ({service}): {len(audited)} packages audited, no known "
                f"vulnerabilities ({skipped} skipped: not on PyPI or editable)"
            )
            return 0
        reasons.append(f"{service}: none of {len(deps)} packages could be audited")
    print("pip-audit: NOT AUDITED — the vulnerability services could not be used from here:")
    for r in reasons:
        print(f"  {r}")
    print("  (no network or a local package mirror; run `make audit` where PyPI/OSV is reachable)")
    return 2 if strict else 0


if __name__ == "__main__":
    sys.exit(main())
