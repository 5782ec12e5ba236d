"""Claims of paper 5 on the inverted pendulum, each verdict computed from the run's numbers.
"""

from __future__ import annotations

from nanoctl.experiments.pendulum.config import Config
from nanoctl.experiments.registry import claim

#: 'Near optimal' threshold of the claims (ours): cost_total within this factor of the optimum.
NEAR_OPTIMAL_RATIO = 1.10
#: 'The observer estimates the state' threshold (ours): RMS velocity error below this fraction of the peak velocity.
OBSERVER_TOL = 0.05


def _conditions_text(conds: list[dict]) -> str:
    """'(34) l1 = 0.8 not in (-0.577, 0.577)'-style list of the conditions that fail, from their numbers."""
    bad = [f"{c['equation']}: {c['condition']} = {c['value']:.3g} not in ({c['lower']:.3g}, {c['upper']:.3g})"
           for c in conds if not c["holds"]]
    return "; ".join(bad) if bad else "all hold"


def _failures_text(row: dict) -> str:
    """How the failed trials of a row failed, from its counts."""
    fails = row["trials"] - row["successes"]
    if fails == 0:
        return "no trial failed"
    div = row["diverged"]
    return (f"{fails} failed: {div} diverged, {fails - div} did not stay within the success band to the end "
            "of the run")


def _claims(cfg: Config, rows: dict, ablation: dict, ablation_tracking: dict, gains: dict, observer: dict,
            opt) -> list[dict]:
    """The claims of paper 5 on the pendulum, each verdict and explanation computed from this run's numbers."""
    T = cfg.trials
    near = NEAR_OPTIMAL_RATIO
    sf, of = rows["state_feedback"], rows["output_feedback"]
    sft, oft = rows["state_feedback_tracking"], rows["output_feedback_tracking"]
    sfp, ofp = rows["state_feedback_as_printed"], rows["output_feedback_as_printed"]
    zc, op = rows["zero_control"], rows["optimum"]
    tr = cfg.state_feedback
    t1 = gains["state_feedback_as_printed"]["theorem1"]
    t2 = gains["state_feedback_as_printed"]["theorem2"]
    t1w = gains["state_feedback_tracking"]["theorem1"]

    def ratio(row):
        r = row["cost_ratio_to_optimum"]
        return "n/a (optimum not converged)" if r is None else f"{r:.3g}"

    claims = [
        claim(f"State feedback succeeds in 100 of 100 trials: the scheme as printed ({T} trials, no bound)",
              "100/100", f"{sfp['successes']}/{T} ({sfp['diverged']} diverged)", sfp["successes"] == T,
              f"{_failures_text(sfp)}. Printed critic update (24) (a recursion of gain 1/gamma = "
              f"{1 / cfg.state_feedback_as_printed.gamma:.3g}), J-bar weight 1 in (28) and the literal mapping "
              "x2 = theta + T omega; Theorem 1 conditions: " + _conditions_text(t1) + "."),
        claim(f"State feedback succeeds in 100 of 100 trials: our working design ({T} trials, "
              f"|F| <= {cfg.torque_bound:g} N m)", "100/100", f"{sf['successes']}/{T}", sf["successes"] == T,
              f"{_failures_text(sf)}. Ours: model learned online by recursive least squares, critic trained by "
              "Bellman sweeps through it, action = argmin R u^2 + V(next state) (nanoctl.control.model_learning_critic)."),
        claim(f"State feedback succeeds in 100 of 100 trials: the previous working variant of paper 5's scheme "
              f"({T} trials)", "100/100", f"{sft['successes']}/{T}", sft["successes"] == T,
              f"{_failures_text(sft)}. Filtered error e = theta + {tr.lam:g} omega, critic rule {tr.critic_rule}, "
              f"J-bar weight {tr.jbar_weight:g}, anti-windup {tr.anti_windup}, alpha_a = {tr.alpha_a:g}."),
        claim(f"Output feedback succeeds in 100 of 100 trials: the scheme as printed ({T} trials)", "100/100",
              f"{ofp['successes']}/{T} ({ofp['diverged']} diverged)", ofp["successes"] == T,
              f"{_failures_text(ofp)}. The printed observer (36)/(52) has no output injection; Theorem 2 "
              "conditions: " + _conditions_text(t2) + "."),
        claim(f"Output feedback succeeds in 100 of 100 trials: our working design ({T} trials)", "100/100",
              f"{of['successes']}/{T}", of["successes"] == T,
              f"{_failures_text(of)}. The same design on the measured angle only: the learned model predicts the "
              f"velocity, the angle corrects it (gain L = {cfg.model_learning.observer_gain:g})."),
        claim(f"Output feedback succeeds in 100 of 100 trials: the previous working variant ({T} trials)", "100/100",
              f"{oft['successes']}/{T}", oft["successes"] == T,
              f"{_failures_text(oft)}. Residual NN observer (alpha_o = {cfg.observer.alpha_o:g}) feeding the "
              "previous working controller."),
        claim("Theorem 1 conditions (32)-(35) hold for the Table 1 parameters", "implied",
              {c["equation"]: c["holds"] for c in t1}, all(c["holds"] for c in t1), _conditions_text(t1) + "."),
        claim("Theorem 2 conditions (53)-(54) hold for the Table 1 parameters", "implied",
              {c["equation"]: c["holds"] for c in t2}, all(c["holds"] for c in t2), _conditions_text(t2) + "."),
        claim("Theorem 1 conditions hold for the previous working variant", "(conditions of the theorem)",
              {c["equation"]: c["holds"] for c in t1w}, all(c["holds"] for c in t1w),
              _conditions_text(t1w) + ". The working design (model-learning critic) is outside the theorems: "
              + gains["state_feedback"]["reason"] + "."),
    ]
    # Near-optimality: both feedback designs, on the undiscounted cost charged.
    rs, ro = sf["cost_ratio_to_optimum"], of["cost_ratio_to_optimum"]
    verdict = None
    if rs is not None and ro is not None:
        verdict = bool(rs <= near and ro <= near and sf["successes"] == T and of["successes"] == T)
    worse = [k for k, r in (("state feedback", rs), ("output feedback", ro)) if r is not None and r > near]
    claims.append(claim(
        "The controller is near optimal: its cost approaches the optimum (state and output feedback)", "near optimal",
        f"cost_total ratio to the optimum: state feedback {ratio(sf)} ({sf['successes']}/{T}), output feedback "
        f"{ratio(of)} ({of['successes']}/{T}); previous variant {ratio(sft)} / {ratio(oft)}; LQR {ratio(rows['lqr'])}",
        verdict,
        ("The optimum did not converge: no verdict. " if not op["converged"] else "")
        + f"'Near' = within {near:g} of the known-model optimum of the same undiscounted cost (our threshold, not "
        f"the paper's; the optimum knows the model, the start and the noise-free future). "
        + (f"Over the threshold: {', '.join(worse)}." if worse else "Both designs are within it.")))
    claims.append(claim(
        "The scheme as printed or its previous working variant is near optimal", "near optimal",
        f"previous variant: state feedback {ratio(sft)}, output feedback {ratio(oft)}",
        None if sft["cost_ratio_to_optimum"] is None or oft["cost_ratio_to_optimum"] is None
        else bool(sft["cost_ratio_to_optimum"] <= near and oft["cost_ratio_to_optimum"] <= near),
        f"Same threshold {near:g}; the as-printed scheme has no finite cost (it diverges: "
        f"{sfp['diverged']}/{T} and {ofp['diverged']}/{T})."))
    # The discounted cost (2) as a measure of quality: does it rank doing nothing below the optimum?
    if op["cost"] and zc["cost"] is not None:
        gap = zc["cost"] / op["cost"] - 1.0
        ranks_wrong = zc["cost"] < op["cost"]
        claims.append(claim(
            f"The discounted cost (2) with gamma = {cfg.state_feedback.gamma:g} measures control quality",
            "used as the criterion",
            f"zero control scores {zc['cost']:.4g}, the optimum's trajectory {op['cost']:.4g} "
            f"({100 * abs(gap):.3g} % {'below' if gap < 0 else 'above'}); undiscounted: zero control "
            f"{ratio(zc)} x the optimum",
            not ranks_wrong,
            (f"At gamma = {cfg.state_feedback.gamma:g} and T = {cfg.dt:g} s only the first steps count: doing "
             f"nothing scores {100 * abs(gap):.3g} % below the optimum's trajectory, which spends torque at the "
             "start to swing up, so (2) ranks doing nothing first. " if ranks_wrong else
             "The discounted cost ranks doing nothing above the optimum here. ")
            + "Quality is judged on the undiscounted cost over the run (cost_total)."))
    # The critic matters (working design) and the J-bar path of the previous variant.
    w, off = ablation.get("working"), ablation.get("critic_off")
    if w and off and w["cost_total"] is not None:
        inc = (off["cost_total"] / w["cost_total"] - 1.0) if off["cost_total"] is not None else None
        claims.append(claim(
            "The critic NN improves the control (the action is shaped by the critic's cost-to-go, Sec. III.D)",
            "critic shapes the action",
            f"working: {w['successes']}/{cfg.sweep_trials}, cost_total {w['cost_total']:.4g}; critic_off: "
            f"{off['successes']}/{cfg.sweep_trials}, cost_total "
            + (f"{off['cost_total']:.4g} ({100 * inc:+.3g} %)" if inc is not None else "inf (diverged)"),
            bool(inc is None or inc >= 0.05),
            "critic_off: the action minimises R u^2 + Q theta(k+1)^2 of the learned model's next state instead of "
            "R u^2 + V(next state), everything else equal; 'improves' = at least 5 % cheaper (our threshold)."))
    ab0, ab1 = ablation_tracking.get("working"), ablation_tracking.get("no J-bar (critic unused)")
    if ab0 and ab1 and ab0["cost_total"] is not None and ab1["cost_total"] is not None:
        d = ab0["cost_total"] / ab1["cost_total"] - 1.0
        claims.append(claim(
            "In paper 5's scheme the critic improves the control (previous working variant, through J-bar)",
            "critic shapes the action",
            f"J-bar weight {tr.jbar_weight:g}: cost_total {ab0['cost_total']:.4g}; J-bar weight 0: "
            f"{ab1['cost_total']:.4g} ({100 * d:+.3g} %)",
            bool(d <= -0.05),
            "The critic reaches the action of (28) only through J-bar; 'improves' = at least 5 % cheaper with it "
            f"(our threshold); here the difference is {100 * abs(d):.2g} %."))
    # The observer estimates the unmeasured states (Sec. IV, paper 5).
    ob, obt = observer["output_feedback"], observer["output_feedback_tracking"]
    if ob["omega_error_relative"] is not None:
        claims.append(claim(
            "The NN observer estimates the unmeasured states (Sec. IV, paper 5)", "estimates converge",
            f"velocity estimate error after the first second (trial 0): working design "
            f"{ob['omega_error_rms_rad_s']:.3g} rad/s RMS ({100 * ob['omega_error_relative']:.3g} % of the peak "
            "velocity)" + (f"; previous variant {obt['omega_error_rms_rad_s']:.3g} rad/s "
                           f"({100 * obt['omega_error_relative']:.3g} %)" if obt["omega_error_relative"] is not None
                           else ""),
            bool(ob["omega_error_relative"] < OBSERVER_TOL),
            f"'Estimates' = RMS error after 1 s below {100 * OBSERVER_TOL:g} % of the peak velocity (our threshold)."))
    return claims
