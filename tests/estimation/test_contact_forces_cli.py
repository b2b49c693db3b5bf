"""``prbcas estimate CONFIG --curvatures FILE --contacts K``: the contact estimate as JSON, and its refusals."""

from __future__ import annotations

import json

import numpy as np
from test_contact_forces_reference import shoot

from prbcas import cli

S, EI = 50.0, 17.185


def run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if out.out.strip() else None), out.err


def test_contacts_from_curvatures(tmp_path, capsys):
    cfg = tmp_path / "member.toml"
    cfg.write_text(f'[beam]\nlength = {S}\nEI = {EI}\n[loads]\nkind = "grid"\nfx = [-1.0, 1.0, 3]\n')
    sk = np.linspace(1.0, 49.0, 25)
    kappa = shoot(S, EI, [30.0], [[-0.005, 0.02]])(sk)[:, 3]
    data = tmp_path / "kappa.csv"
    data.write_text("s,kappa\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(sk, kappa)))
    code, out, err = run(capsys, "estimate", cfg, "--curvatures", data, "--sigma", 1e-6, "--contacts", 1)
    assert code == 0, err
    assert out["kind"] == "contact-forces" and out["contacts"] == 1
    assert abs(out["arc"][0] - 30.0) <= 1e-4 * S
    assert np.allclose(out["forces"][0], [-0.005, 0.02], rtol=0, atol=1e-5 * 0.02)
    assert len(out["std"]) == 3 and len(out["covariance"]) == 3
    code, out, err = run(capsys, "estimate", cfg, "--curvatures", data, "--contacts", 0)
    assert code == 2 and "positive integer" in err
    code, out, err = run(capsys, "estimate", cfg, "--curvatures", data, "--tip", "free")
    assert code != 0 and "--contacts" in err
