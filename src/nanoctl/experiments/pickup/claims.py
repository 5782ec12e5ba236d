"""Claims of paper 1 checked by the ``pickup`` experiment, each verdict computed from the run's numbers.
"""

from __future__ import annotations

from nanoctl.experiments.pickup.config import COST_UNITS, Config
from nanoctl.experiments.pickup.score import paper_ordering
from nanoctl.experiments.registry import claim

#: Claims' thresholds (ours): oscillation index below which the force "does not oscillate much", and the
#: factor on J within which the high-gain-observer design "works as" the state-feedback one.
OSCILLATION_INDEX = 2.0
HGO_COST_FACTOR = 1.5


def _oscillation_and_noise_claims(cfg: Config, per: dict, sens: dict | None, out: list[dict]) -> None:
    """Paper 1's checkable claims on oscillation (Figs. 9, 11), the HGO (Figs. 12-13) and noise, from this run."""
    # Oscillation of the applied force (Figs. 9, 11): total variation over twice the peak, after contact.
    def osc(k):
        tv, pk = per[k]["force_tv_after_contact_N"]["mean"], per[k]["peak_force_N"]["mean"]
        return None if tv is None or not pk else tv / (2.0 * pk)

    idx = {k: osc(k) for k in ("pd", "robust", "critic", "critic_hgo") if k in per}
    for k, fig, what in (("robust", "Fig. 9", "The robust controller applies the force without large oscillation"),
                         ("critic", "Fig. 11", "The NN controller avoids oscillation of the applied force")):
        if k in idx:
            v = idx[k]
            out.append(claim(f"{what} ({fig})", "no large oscillation", {"oscillation_index": v, **{
                f"{q}_index": idx[q] for q in idx if q != k}}, None if v is None else bool(v < OSCILLATION_INDEX),
                "oscillation index = total variation of F_ext after contact / (2 x peak |F_ext|): 0.5 for a "
                f"monotone rise, +1 per full swing of the peak amplitude; 'no large oscillation' = below "
                f"{OSCILLATION_INDEX:g} (our threshold)" + (f"; here {v:.3g}" if v is not None else
                                                           "; no contact, no figure")))
    if "critic_hgo" in per and "critic" in per:
        h, c = per["critic_hgo"], per["critic"]
        jh, jc = h["cost"]["mean"], c["cost"]["mean"]
        ok = bool(h["captured_fraction"] >= c["captured_fraction"] and jh is not None and jc is not None
                  and jh <= HGO_COST_FACTOR * jc)
        out.append(claim("With the high-gain observer (output feedback) the NN controller still picks up the ball "
                         "(Figs. 12-13)", "works as with the full state",
                         {"captured_fraction_hgo": h["captured_fraction"], "captured_fraction_state": c["captured_fraction"],
                          "J_hgo": jh, "J_state": jc}, ok,
                         f"'works' = captured in at least as many seeds and J within {HGO_COST_FACTOR:g}x of the "
                         "state-feedback NN (our threshold); here "
                         + (f"J ratio {jh / jc:.3g}" if jh is not None and jc else "no finite J")))
    if sens is not None and "robust" in per and "critic" in per:
        rows = {r["change"]: r for r in sens["one_at_a_time"]}
        a, b = rows.get("as configured"), rows.get("no force noise")
        if a and b:
            u = cfg.cost.units
            inc = {k: (a[f"J_{u}"][k] / b[f"J_{u}"][k] - 1.0) if a[f"J_{u}"].get(k) and b[f"J_{u}"].get(k) else None
                   for k in ("robust", "critic")}
            ok = None if None in inc.values() else bool(inc["critic"] < inc["robust"])
            out.append(claim("The NN controller tolerates the force noise better than the robust one", "better",
                             {"J_increase_with_noise": inc}, ok,
                             "relative increase of J from no force noise to the configured noise, same seeds"
                             + ("" if ok is None else f": NN {100 * inc['critic']:+.3g} %, robust "
                                                      f"{100 * inc['robust']:+.3g} %")))


def check_claims(cfg: Config, per: dict, sens: dict | None) -> list[dict]:
    out = []
    have = all(k in per for k in ("pd", "robust", "critic"))
    if have:
        J = {k: per[k]["cost"]["mean"] for k in ("pd", "robust", "critic")}
        order = paper_ordering(J)
        n_match = None if sens is None else sens["n_paper_ordering"]
        out.append(claim("Table 1: J(PD) > J(robust) > J(NN)", "539.45 > 231.63 > 168.75",
                         {k: round(v, 6) for k, v in J.items()}, order,
                         f"as run (defaults, J in {cfg.cost.units}); the sensitivity study found the ordering in "
                         f"{n_match} of {None if sens is None else sens['n_combinations']} combinations of the "
                         "unstated choices (any of three unit readings)."))
        ratios = {k: J[k] / J["pd"] if J["pd"] else None for k in ("robust", "critic")}
        out.append(claim("Table 1 ratios to PD: robust 0.43, NN 0.31", {"robust": 0.429, "critic": 0.313},
                         ratios, bool(ratios["robust"] and ratios["critic"]
                                      and abs(ratios["robust"] - 0.429) < 0.1 and abs(ratios["critic"] - 0.313) < 0.1),
                         "ratio of mean costs over the seeds; within 0.1 counts as holding"))
    for k in ("robust", "critic"):
        if k in per:
            ct = per[k]["capture_time_s"]["mean"]
            frac = per[k]["captured_fraction"]
            holds = bool(frac > 0.5 and ct is not None and 0.3e-3 <= ct <= 3e-3)
            out.append(claim(f"capture around 1e-3 s with the {k} controller", 1e-3,
                             {"capture_time_s": ct, "captured_fraction": frac,
                              "contact_time_s": per[k]["contact_time_s"]["mean"]}, holds,
                             "capture = D_2 within tolerance of D_0 with the ball lifted >= lift_threshold, "
                             "held to the end of the run"))
    if "pd" in per:
        ctp = per["pd"]["capture_time_s"]["mean"]
        others = [per[k]["capture_time_s"]["mean"] for k in ("robust", "critic") if k in per]
        holds = None
        if others and all(o is not None for o in others):
            holds = bool(ctp is None or ctp > max(others))
        out.append(claim("PD captures later than robust and NN (or not at all)", "later",
                         {"pd_capture_time_s": ctp, "pd_contact_time_s": per["pd"]["contact_time_s"]["mean"]}, holds,
                         "None = robust/NN captured in no seed, so 'later' cannot be compared; PD with k_v = 5, "
                         "Lambda = 1e-3 has poles -5 and -1e-3 1/s, effectively open loop over 3.2 ms"))
        tvs = {k: per[k]["force_tv_N"]["mean"] for k in per}
        base = [k for k in ("robust", "critic") if k in tvs]
        out.append(claim("PD applied force the most oscillatory", "Fig. 7 vs 9, 11",
                         tvs, bool(base and all(tvs["pd"] > tvs[k] for k in base)),
                         "total variation of F_ext over the run [N], mean over seeds"))
    _oscillation_and_noise_claims(cfg, per, sens, out)
    if "adaptive" in per and "robust" in per:
        Ja = {u: {k: per[k]["cost_all_units"][u]["mean"] for k in ("pd", "robust", "adaptive") if k in per}
              for u in COST_UNITS}
        if "pd" in per:
            out.append(claim("Table 1's ordering with our adaptive NN in place of the paper's NN", "PD > robust > NN",
                             {u: {"holds": paper_ordering(Ja[u], "adaptive"), **Ja[u]} for u in COST_UNITS},
                             None, "not the paper's controller (not testable against the paper); per cost-unit "
                             "reading; sensitivity: n_ordering_with_ours_as_nn"))
        out.append(claim("ours: adaptive NN that learns F(X) against the robust controller", None,
                         {"adaptive_J": per["adaptive"]["cost"]["mean"], "robust_J": per["robust"]["cost"]["mean"],
                          "adaptive_contact_s": per["adaptive"]["contact_time_s"]["mean"],
                          "adaptive_captured_fraction": per["adaptive"]["captured_fraction"]}, None,
                         "not a claim of the paper; our controller uses its own gains (docs/pickup.md)"))
    return out
