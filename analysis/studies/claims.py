"""The paper's claims (Section 6) set beside what the toolkit measures, with a verdict each.

Verdicts: "holds", "does not hold", or "not comparable" (with the reason). A claim that
something is "significantly" smaller or faster is read as at least SIGNIFICANT (10 %) better
than every rival named; settling uses the 2 % band of the step."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ...model.dynamics import CHANNELS
from ...sim.metrics import iae_after, step_metrics

__all__ = ["Claim", "SIGNIFICANT", "claims_for_case", "LABELS"]

SIGNIFICANT = 0.10
LABELS = {"ladrc": "LADRC", "bp-ladrc": "BP-LADRC", "bp-aladrc": "BP-ALADRC",
          "bp-aladrc-nomass": "BP-ALADRC without mass law", "dsadrc": "DSADRC"}


@dataclass(frozen=True)
class Claim:
    case: int
    paper: str        # the paper's words
    measured: str     # what the toolkit measured
    verdict: str      # holds | does not hold | not comparable
    note: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def _m(results, name, ch):
    r = results[name]
    return step_metrics(r.t, r[ch], r[f"{ch}_ref"])


def _fmt(v, unit="s"):
    return "not reached" if v is None else f"{v:.2f} {unit}"


def _failed(results, names):
    bad = [n for n in names if not results[n].ok]
    return f"run failed: {', '.join(bad)}" if bad else ""


def _fluctuation(r, t_from: float = 4.0) -> dict:
    """RMS of the tracking error after t_from [SI/rad], per channel."""
    late = r.t >= t_from
    if not late.any():
        return {ch: float("nan") for ch in CHANNELS}
    return {ch: float(np.sqrt(np.mean((r[f"{ch}_ref"][late] - r[ch][late]) ** 2)))
            for ch in CHANNELS}


def _better(a: float, others: list[float]) -> bool:
    return all(a <= (1 - SIGNIFICANT) * o for o in others)


def _case1(res, time_claims=None) -> list[Claim]:
    names = ("bp-aladrc", "dsadrc", "ladrc")
    fail = _failed(res, names)
    out = []
    settle = {n: _m(res, n, "z").settling_time for n in names}
    judged = {tc.controller: tc for tc in (time_claims or ())}
    for name, words in (("bp-aladrc", "BP-ALADRC ... reach[es] stability within 1 s"),
                        ("dsadrc", "DSADRC ... reach[es] stability within 1.2 s"),
                        ("ladrc", "LADRC needs 2.3 s to achieve stable tracking")):
        measured = f"settling time (2 %) {_fmt(settle[name])}"
        tc = judged.get(name)
        if tc is not None:         # against the time-optimal bound (analysis/studies/limits.py)
            out.append(Claim(1, f"Altitude: {words}", measured + f"; bound {tc.bound:.2f} s",
                             tc.verdict, tc.reason))
            continue
        out.append(Claim(1, f"Altitude: {words}", measured,
                         "not comparable", "an absolute time of the paper's own, unpublished "
                         "gains; the ordering is checked below" + (f"; {fail}" if fail else "")))
    valid = all(v is not None for v in settle.values())
    ordered = valid and settle["bp-aladrc"] < settle["dsadrc"] < settle["ladrc"]
    out.append(Claim(1, "Altitude: BP-ALADRC settles first, then DSADRC, then LADRC "
                        "(1 s < 1.2 s < 2.3 s)",
                     "settling time (2 %): " + ", ".join(f"{LABELS[n]} {_fmt(v)}"
                                                          for n, v in settle.items()),
                     "holds" if ordered else "does not hold", fail))
    rise = {n: _m(res, n, "z").rise_time for n in names}
    fastest = min(rise, key=lambda n: rise[n] if rise[n] is not None else np.inf)
    # nobody rising is no ranking (min() would have named the first controller fastest)
    none_rise = all(v is None for v in rise.values())
    out.append(Claim(1, "Altitude: BP-ALADRC has the fastest tracking speed",
                     "rise time 10-90 %: " + ", ".join(f"{LABELS[n]} {_fmt(v)}"
                                                       for n, v in rise.items()),
                     "not comparable" if none_rise else
                     "holds" if fastest == "bp-aladrc" else "does not hold",
                     "; ".join(x for x in ("no controller rises to 90 %" if none_rise else "",
                                           fail) if x)))
    for ch, word in (("phi", "roll"), ("theta", "pitch")):
        os_ = {n: _m(res, n, ch).overshoot for n in names}
        others = [os_["dsadrc"], os_["ladrc"]]
        measured = "overshoot: " + ", ".join(f"{LABELS[n]} {v:.2f} %" for n, v in os_.items())
        if max(os_.values()) < 0.5:
            verdict, note = "not comparable", "no controller overshoots by 0.5 % or more here"
        elif max(others) < 0.5:
            verdict, note = "does not hold", "DSADRC and LADRC do not overshoot (< 0.5 %) here"
        else:
            verdict = "holds" if _better(os_["bp-aladrc"], others) else "does not hold"
            note = ""
        out.append(Claim(1, f"{word.capitalize()}: BP-ALADRC has significantly less overshoot "
                            "than DSADRC and LADRC", measured, verdict,
                         "; ".join(x for x in (note, fail) if x)))
    rise = {n: _m(res, n, "psi").rise_time for n in names}
    valid = all(v is not None for v in rise.values())
    out.append(Claim(1, "Yaw: BP-ALADRC was significantly faster to respond",
                     "rise time 10-90 %: " + ", ".join(f"{LABELS[n]} {_fmt(v)}"
                                                       for n, v in rise.items()),
                     ("holds" if valid and _better(rise["bp-aladrc"],
                                                   [rise["dsadrc"], rise["ladrc"]])
                      else "does not hold"), fail))
    return out


def _case2(res) -> list[Claim]:
    names = ("bp-aladrc", "bp-ladrc", "ladrc")
    fail = _failed(res, names)
    fl = {n: _fluctuation(res[n]) for n in names}
    scale = {ch: abs(res["ladrc"][f"{ch}_ref"][-1]) for ch in CHANNELS}
    score = {n: sum(fl[n][ch] / scale[ch] for ch in CHANNELS) for n in names}
    out = [Claim(2, "When disturbed, the tracking-curve fluctuation of BP-ALADRC is the smallest",
                 "RMS error for t >= 4 s, summed over channels relative to each step: "
                 + ", ".join(f"{LABELS[n]} {v:.2e}" for n, v in score.items()),
                 "holds" if min(score, key=score.__getitem__) == "bp-aladrc" else "does not hold",
                 fail)]
    rise = {n: np.mean([(_m(res, n, ch).rise_time or np.inf) for ch in CHANNELS]) for n in names}
    order = sorted(rise, key=rise.__getitem__)
    out.append(Claim(2, "BP-ALADRC has the fastest tracking speed, while LADRC has the slowest",
                     "mean rise time over channels: " + ", ".join(f"{LABELS[n]} {v:.3f} s"
                                                                  for n, v in rise.items()),
                     "holds" if order[0] == "bp-aladrc" and order[-1] == "ladrc"
                     else "does not hold",
                     fail))
    os_ = {n: max(_m(res, n, ch).overshoot for ch in CHANNELS) for n in names}
    out.append(Claim(2, "The overshoot of BP-ALADRC is significantly smaller than that of BP-LADRC "
                        "without the PD adaptive law",
                     "largest overshoot over channels: " + ", ".join(f"{LABELS[n]} {v:.2f} %"
                                                                     for n, v in os_.items()),
                     "holds" if _better(os_["bp-aladrc"], [os_["bp-ladrc"]]) else "does not hold",
                     fail))
    out.append(Claim(2, "The introduction of BP can reduce the overshoot and speed up the response",
                     f"BP-LADRC vs LADRC: largest overshoot {os_['bp-ladrc']:.2f} % vs "
                     f"{os_['ladrc']:.2f} %, mean rise time {rise['bp-ladrc']:.3f} s vs "
                     f"{rise['ladrc']:.3f} s",
                     "holds" if os_["bp-ladrc"] < os_["ladrc"] and rise["bp-ladrc"] < rise["ladrc"]
                     else "does not hold", fail))
    r = res["bp-aladrc"]
    moves = {ch: (float(r[f"kp_hat_{ch}"].min() / r[f"kp_hat_{ch}"][0]),
                  float(r[f"kp_hat_{ch}"].max() / r[f"kp_hat_{ch}"][0])) for ch in CHANNELS}
    moved = all(hi - lo > 0.01 for lo, hi in moves.values())
    out.append(Claim(2, "kp and kd of the PD controller are adjusted timely on the basis of the "
                        "system state (Fig. 9)",
                     "kp_hat / kp0 range: " + ", ".join(f"{ch} [{lo:.3f}, {hi:.3f}]"
                                                        for ch, (lo, hi) in moves.items()),
                     "holds" if moved else "does not hold",
                     "qualitative claim: holds if kp_hat moves by more than 1 % in every channel; "
                     "the adaptation rates were tuned on this seed (in-sample)"
                     + (f"; {fail}" if fail else "")))
    return out


def _case3(res) -> list[Claim]:
    names = ("bp-aladrc", "bp-aladrc-nomass")
    fail = _failed(res, names)
    out = []
    for ch, word in (("phi", "roll"), ("theta", "pitch")):
        a, b = _m(res, "bp-aladrc", ch).overshoot, _m(res, "bp-aladrc-nomass", ch).overshoot
        if max(a, b) < 0.5:
            verdict, note = "not comparable", "neither overshoots (< 0.5 %)"
        else:
            verdict, note = ("holds" if _better(a, [b]) else "does not hold"), ""
        out.append(Claim(3, f"Without the mass adaptive law the {word} overshoot is significantly "
                            "larger", f"overshoot: with {a:.2f} %, without {b:.2f} %", verdict,
                         "; ".join(x for x in (note, fail) if x)))
    ra = np.mean([(_m(res, "bp-aladrc", ch).rise_time or np.inf) for ch in CHANNELS])
    rb = np.mean([(_m(res, "bp-aladrc-nomass", ch).rise_time or np.inf) for ch in CHANNELS])
    out.append(Claim(3, "Without the mass law the response speed is not as good",
                     f"mean rise time: with {ra:.3f} s, without {rb:.3f} s",
                     "holds" if _better(ra, [rb]) else "does not hold",
                     "the steps are over before the release starts at 2 s, so this measures "
                     "Case 1's transient" + (f"; {fail}" if fail else "")))
    iae = {n: iae_after(res[n], 2.0) for n in names}
    out.append(Claim(3, "The mass adaptive law effectively reduces the error caused by the load "
                        "mass change", f"altitude IAE from the start of the release (2 s): with "
                        f"{iae['bp-aladrc']:.3f} m s, without {iae['bp-aladrc-nomass']:.3f} m s",
                     "holds" if _better(iae["bp-aladrc"], [iae["bp-aladrc-nomass"]])
                     else "does not hold",
                     fail))
    return out


def claims_for_case(case: int | str, results: dict, time_claims=None) -> list[Claim]:
    """The claims of one case study, from ``results`` keyed by controller name.

    A claim about a run that failed or diverged is "not comparable", whatever the numbers.
    ``time_claims`` (:func:`.limits.judge_time_claims`) judge the paper's absolute settling
    times against the time-optimal bound; without them those stay "not comparable".
    """
    if case not in (1, 2, 3):          # the hover case is ours: the paper claims nothing there
        return []
    claims = (_case1(results, time_claims) if case == 1 else
              {2: _case2, 3: _case3}[case](results))
    return [Claim(c.case, c.paper, c.measured, "not comparable", c.note) if "run failed" in c.note
            else c for c in claims]

