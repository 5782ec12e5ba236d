"""Claims of paper 5 on the two-link arm, each verdict computed from the run's numbers.
"""

from __future__ import annotations

from nanoctl.experiments.registry import claim
from nanoctl.experiments.two_link.config import Config

NEAR_OPTIMAL_RATIO = 1.5  # the claims' threshold (ours) on the ratio to the band optimum
OBSERVER_TOL = 0.05  # 'the observer estimates the state' (ours): RMS velocity error below this fraction of the peak


def _conds_text(conds: list[dict]) -> str:
    bad = [f"{c['equation']}: {c['condition']} = {c['value']:.3g} not in ({c['lower']:.3g}, {c['upper']:.3g})"
           for c in conds if not c["holds"]]
    return "; ".join(bad) if bad else "all hold"


def _claims(cfg: Config, rows: dict, gains: dict, ablation: dict | None = None,
            observer: dict | None = None) -> list[dict]:
    """Claims of paper 5 on the arm, each verdict and explanation computed from this run's numbers."""
    sf, of = rows["state_feedback"], rows["output_feedback"]
    sft, oft = rows["state_feedback_tracking"], rows["output_feedback_tracking"]
    sfp, ofp = rows["state_feedback_as_printed"], rows["output_feedback_as_printed"]
    band = cfg.settle_band_deg
    w = cfg.state_feedback
    ml = cfg.model_learning

    def fe(row):
        return "n/a" if row["final_error_deg"] is None else f"{row['final_error_deg']:.3g} deg"

    def st(row):
        return "" if row.get("settling_time_s") is None else f", mean settling time {row['settling_time_s']:.3g} s"

    def how(row):
        if row["settled"] == row["trials"]:
            return f"all {row['trials']} settled"
        return (f"{row['trials'] - row['settled']} of {row['trials']} not within {band} deg at the end "
                f"({row['diverged']} diverged); mean final error {fe(row)}")

    def ratio(row):
        r = row.get("cost_ratio_to_optimum")
        return "n/a" if r is None else f"{r:.3g}"

    o = rows.get("optimum")
    t1 = gains["state_feedback_as_printed"]["theorem1"]
    claims = [
        claim("State feedback brings the arm back to zero (Fig. 6): the scheme as printed (Table 2)", "accomplished",
              f"{sfp['settled']}/{sfp['trials']} within {band} deg; final error {fe(sfp)}",
              sfp["settled"] == sfp["trials"],
              f"{how(sfp)}. Table 2's alpha_a = {cfg.state_feedback_as_printed.alpha_a:g}."),
        claim("State feedback brings the arm back to zero (Fig. 6): our working design", "accomplished",
              f"{sf['settled']}/{sf['trials']} within {band} deg in {cfg.duration_s:g} s{st(sf)}; final error {fe(sf)}",
              sf["settled"] == sf["trials"],
              f"{how(sf)}. Online model-learning critic (ours): RLS model with learned gravity, Riccati critic "
              f"with the goal of holding the band from {ml.settle_time_s:g} s (hold weight {ml.hold_weight:g}), input "
              f"gain guessed a factor {ml.input_gain_factor:g} of the true one."),
        claim("State feedback brings the arm back to zero (Fig. 6): the previous working variant", "accomplished",
              f"{sft['settled']}/{sft['trials']} within {band} deg{st(sft)}; final error {fe(sft)}",
              sft["settled"] == sft["trials"],
              f"{how(sft)}. Fixed -kv e_n term (kv = {w.kv:g}), filtered error with lambda = {w.lam:g} s, "
              f"alpha_a = {w.alpha_a:g}, critic rule {w.critic_rule}, J-bar weight {w.jbar_weight:g}."),
        claim("Output feedback brings the arm back to zero (Fig. 7): the scheme as printed", "accomplished",
              f"{ofp['settled']}/{ofp['trials']}; final error {fe(ofp)}", ofp["settled"] == ofp["trials"],
              f"{how(ofp)}."),
        claim("Output feedback brings the arm back to zero (Fig. 7): our working design", "accomplished",
              f"{of['settled']}/{of['trials']}{st(of)}; final error {fe(of)}", of["settled"] == of["trials"],
              f"{how(of)}. Angles measured only; the learned model predicts, the angles correct the velocity "
              f"(L = {ml.observer_gain:g}); the model learns from second differences of the measured angles."),
        claim("Output feedback brings the arm back to zero (Fig. 7): the previous working variant", "accomplished",
              f"{oft['settled']}/{oft['trials']}{st(oft)}; final error {fe(oft)}", oft["settled"] == oft["trials"],
              f"{how(oft)}. Residual NN observer, b0 = {cfg.observer.b0:g}."),
    ]
    rs, ro = sf.get("cost_ratio_to_optimum"), of.get("cost_ratio_to_optimum")
    over = [nm for nm, r in (("state feedback", rs), ("output feedback", ro)) if r is not None and r > NEAR_OPTIMAL_RATIO]
    claims.append(claim(
        "Both designs reach the target with low cost (near optimal): our working designs", "lowest cost",
        f"cost beyond gravity, ratio to the optimum that holds the {band} deg band from "
        + (f"{o['band']['settle_by_s']:.3g} s" if o else "-")
        + f": state feedback {ratio(sf)}, output feedback {ratio(of)}; previous variant {ratio(sft)} / {ratio(oft)}; "
        f"PD+gravity {ratio(rows['pd_gravity'])}, LQR {ratio(rows['lqr'])}",
        None if rs is None or ro is None else not over,
        ("No verdict: the band optimum did not converge or did not hold the band, or a design did not settle. "
         if rs is None or ro is None else "")
        + (f"Over the threshold: {', '.join(over)}. " if over else "")
        + f"Near = within {NEAR_OPTIMAL_RATIO:g} of the known-model optimum of the same undiscounted cost that "
        "enters and holds the band by the later of the two working designs' settling times (our threshold). The "
        f"free optimum (no band) ends {rows['optimum_free']['final_error_deg']:.3g} deg off zero."))
    rt = [r for r in (sft.get("cost_ratio_to_optimum"), oft.get("cost_ratio_to_optimum"))]
    claims.append(claim(
        "The scheme of paper 5 (previous working variant) is near optimal", "lowest cost",
        f"ratio to the band optimum: state feedback {ratio(sft)}, output feedback {ratio(oft)}",
        None if None in rt else bool(max(rt) <= NEAR_OPTIMAL_RATIO),
        "The previous variant holds the arm with the fixed feedback kv = "
        f"{w.kv:g} while its action NN learns gravity; ratio to the optimum at the same band time as ours."
        if None not in rt else "No verdict: no converged band optimum or a design did not settle."))
    w0, off = (ablation or {}).get("working"), (ablation or {}).get("critic_off")
    if w0 and off and w0.get("cost_band") is not None:
        inc = None if off.get("cost_band") is None else off["cost_band"] / w0["cost_band"] - 1.0
        side = {nm: f"{r['settled']}/{r['trials']} settled" for nm, r in (("working", w0), ("critic_off", off))}
        off_cost = "diverged or no cost" if inc is None else f"{off['cost_band']:.4g} ({100 * inc:+.3g} %)"
        claims.append(claim(
            "The critic improves the control (the action is shaped by the critic's cost-to-go, Sec. III.D): ours",
            "critic shapes the action",
            f"working: {side['working']}, band-penalised cost {w0['cost_band']:.4g}; "
            f"critic_off: {side['critic_off']}, {off_cost}", bool(inc is None or inc >= 0.05),
            "critic_off: the action minimises R |v|^2 + Q_(k+1) |q(k+1)|^2 of the learned model's next state instead "
            "of R |v|^2 + V_(k+1)(next state), everything else equal. Band-penalised cost = the objective the band "
            "optimum minimises (cost beyond gravity plus the error weight "
            f"{o['band']['weight']:.3g} on Q |q|^2 from {o['band']['settle_by_s']:.3g} s); "
            "'improves' = at least 5 % cheaper (our threshold)." if o else "critic_off: no band optimum."))
    ob = (observer or {}).get("output_feedback", {})
    if ob.get("velocity_error_relative") is not None:
        obt = (observer or {}).get("output_feedback_tracking", {})
        claims.append(claim(
            "The observer estimates the unmeasured states (Sec. IV, paper 5): ours", "estimates converge",
            f"joint-velocity estimate error after 0.1 s (trial 0): {ob['velocity_error_rms_rad_s']:.3g} rad/s RMS "
            f"({100 * ob['velocity_error_relative']:.3g} % of the peak velocity)"
            + (f"; previous variant's NN observer {obt['velocity_error_rms_rad_s']:.3g} rad/s "
               f"({100 * obt['velocity_error_relative']:.3g} %)" if obt.get("velocity_error_relative") is not None else ""),
            bool(ob["velocity_error_relative"] < OBSERVER_TOL),
            f"'Estimates' = RMS error after 0.1 s below {100 * OBSERVER_TOL:g} % of the peak velocity (our threshold)."))
    claims.append(claim(
        "Theorem 1 conditions hold for Table 2", "implied", {c["equation"]: c["holds"] for c in t1},
        all(c["holds"] for c in t1), _conds_text(t1) + "; g(x) = T^2 M^-1 is not diagonal (Assumption 1)."))
    return claims
