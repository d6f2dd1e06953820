"""Acceptance checks read from metrics.csv: what each issue promises, stated once.

Each check names a metrics row (case, model, metric, quantity, section), the comparison and
the tolerance, with the reason in a few words. The report shows them as a pass/fail table, so
a reader sees at a glance what holds and what does not. A check whose label speaks of percent
(``%``) is shown in percent. Each evaluated check carries the stamp (commit, computed_at) of the
row it read, so the report can mark values that an earlier run left.

Dike: every SPH state compared with FEM must be settled (``converged`` = 1; an unsettled field
compared with a static one means nothing): the uncorrected and corrected models always, and any
other SPH model whose rows are present (``--ablation``).
"""
from __future__ import annotations

from dataclasses import dataclass

import pandas as pd


@dataclass(frozen=True)
class Check:
    case: str
    model: str
    metric: str
    limit: float
    what: str
    quantity: str | None = None
    section: str | None = None
    op: str = "<="

    @property
    def percent(self) -> bool:
        """Shown in percent: the label states its tolerance in percent."""
        return "%" in self.what


DIKE_CASES = ("dike_dry", "dike_groundwater")


def _settled(case, model):
    return Check(case, model, "converged", 1.0, f"{case}: {model} state settled before it is compared with FEM",
                 op=">=")


CHECKS = [
    # SPH water core (issue 2)
    *[Check(f"sph_hydrostatic_{d}d", m, "p_rms_rel_err", 0.01, f"{d}D hydrostatic p RMS <= 1% of rho g H ({m})")
      for d in (2, 3) for m in ("sph_corrected",)],
    *[Check(f"sph_hydrostatic_{d}d", m, "p_bottom_rows_rel_err", 0.02, f"{d}D hydrostatic bottom rows <= 2% ({m})")
      for d in (2, 3) for m in ("sph_corrected",)],
    # Observed order of the tank's p error between dx = H/40 and H/80: the wall layer makes the
    # scheme first order at best asymptotically, and a cubic-spline SPH sum is not better than
    # second order, so a value outside [0.3, 2.5] means the error is not converging as SPH does
    # (a merely positive order, the former check, passed a stagnating error).
    Check("sph_hydrostatic_2d", "sph_corrected", "observed_order", 0.3,
          "2D tank: observed order of the p error >= 0.3 (H/40 -> H/80)", op=">="),
    Check("sph_hydrostatic_2d", "sph_corrected", "observed_order", 2.5,
          "2D tank: observed order of the p error <= 2.5 (no faster than SPH can be)"),
    *[Check("sph_poiseuille_2d", m, "u_max_rel_err", 0.02, f"Poiseuille profile within 2% of u_max ({m})")
      for m in ("sph_uncorrected", "sph_corrected")],
    # FEM reference (issue 3)
    Check("fem_plain_layer", "fem", "max_rel_err", 1e-10, "plain layer, P2, dry syy exact", quantity="syy_dry"),
    Check("fem_plain_layer", "fem", "max_rel_err", 1e-10, "plain layer, P2, dry sxx = K0 syy", quantity="sxx_dry"),
    Check("fem_terzaghi", "fem", "max_abs_err_p", 0.005, "Terzaghi isochrones within 0.5%"),
    Check("fem_terzaghi", "fem", "max_abs_err_U", 0.005, "Terzaghi degree of consolidation within 0.5%"),
    *[Check(c, "fem", "mesh_rel_change", 1e-3, f"{c} section {s} converged < 0.1%", section=str(s))
      for c in ("dike_dry", "dike_groundwater") for s in (1, 2, 3)],
    Check("dike_dry", "fem", "solve_s", 5.0, "default dike FEM solve under 5 s"),
    # Dam break (issue 4)
    *[Check(c, "sph_corrected", "mean_abs_dZ", 0.15, f"{c}: corrected front mean |dZ| <= 0.15 (T <= 3)")
      for c in ("dam_break_3d_n2_2", "dam_break_3d_n2_1")],
    *[Check(c, m, "completed_fraction", 1.0, f"{c}: {m} completes its run (0.3 s, the paper's 3000 x 1e-4 s)",
            op=">=")
      for c in ("dam_break_3d_n2_2", "dam_break_3d_n2_1") for m in ("sph_uncorrected", "sph_corrected")],
    *[Check(c, m, "max_wall_penetration_dx", 1.0, f"{c}: {m} water stays out of the walls (< 1 dx deep)")
      for c in ("dam_break_3d_n2_2", "dam_break_3d_n2_1") for m in ("sph_uncorrected", "sph_corrected")],
    # Soil columns (issue 5)
    *[Check("sph_column_dry", m, "syy_rms_rel_err", 0.01, f"dry column E = 10 MPa syy RMS <= 1% ({m})")
      for m in ("sph_uncorrected", "sph_corrected")],
    *[Check("sph_column_dry_soft", m, "syy_rms_rel_err", 0.02, f"dry column E = 0.1 MPa syy RMS <= 2% ({m})")
      for m in ("sph_uncorrected", "sph_corrected")],
    *[Check("sph_column_dry", m, "k0_rel_err", 0.01, f"dry column mean sxx/syy within 1% of K0 ({m})")
      for m in ("sph_uncorrected", "sph_corrected")],
    Check("sph_column_saturated", "sph_corrected", "p_rms_rel_err", 0.01, "saturated column pore pressure within 1%"),
    Check("sph_column_saturated", "sph_corrected", "syy_eff_rms_rel_err", 0.02, "saturated column effective stress within 2%"),
    # SPH Terzaghi against the FEM Biot column at equal E, nu, k, n, K_f and load (issue 11)
    *[Check(c, "sph_corrected", "U_max_abs_err_vs_fem", 0.03,
            f"{c}: SPH degree of consolidation within 3% of the FEM Biot ({d} drainage)")
      for c, d in (("sph_terzaghi", "single"), ("sph_terzaghi_double", "double"))],
    *[Check(c, "sph_corrected", "p_mid_max_rel_err_vs_fem", 0.03,
            f"{c}: SPH mid-depth pore pressure within 3% of the FEM Biot ({d} drainage)")
      for c, d in (("sph_terzaghi", "single"), ("sph_terzaghi_double", "double"))],
    # Walls on any slope (issue 11): the film's continuity rate, tanks and columns tilted 30 degrees
    *[Check("wall_film", "sph_corrected", "max_rel_err", 0.005,
            f"water film on a wall at {a} degrees: corrected drho within 0.5% of the exact rate",
            quantity="drho", section=str(a)) for a in (0, 30, 45, 60)],
    Check("sph_hydrostatic_2d_tilted", "sph_corrected", "p_rms_rel_err", 0.01,
          "2D hydrostatic tank tilted 30 deg: p RMS <= 1% of rho g H (sph_corrected)"),
    Check("sph_hydrostatic_2d_tilted", "sph_corrected", "p_bottom_rows_rel_err", 0.02,
          "2D hydrostatic tank tilted 30 deg: bottom rows <= 2% (sph_corrected)"),
    *[Check("sph_column_dry_tilted", m, "syy_rms_rel_err", 0.01,
            f"dry column tilted 30 deg: axial stress RMS <= 1% ({m})") for m in ("sph_uncorrected", "sph_corrected")],
    *[Check("sph_column_dry_tilted", m, "k0_rel_err", 0.01,
            f"dry column tilted 30 deg: mean lateral/axial within 1% of K0 ({m})")
      for m in ("sph_uncorrected", "sph_corrected")],
    # Seepage (issue 12)
    Check("rectangular_dam", "fem", "discharge_rel_err", 0.005, "rectangular dam: FEM discharge within 0.5% of Dupuit-Charny",
          op="abs<="),
    Check("rectangular_dam", "sph_corrected", "discharge_rel_err", 0.05,
          "rectangular dam: corrected SPH discharge within 5% of Dupuit-Charny", op="abs<="),
    Check("rectangular_dam", "sph_corrected", "steady_rate_mismatch", 0.02,
          "rectangular dam: SPH steady (inflow and outflow rates within 2%)", op="abs<="),
    Check("dike_seepage", "fem", "mesh_rel_change", 0.005, "dike seepage FEM: phreatic line converged < 0.5%",
          quantity="phreatic"),
    *[Check("dike_seepage", "fem", "mesh_rel_l2_change", 0.005,
            f"dike seepage FEM: section {s} pore pressure converged < 0.5%", quantity="p", section=str(s))
      for s in (1, 2, 3)],
    Check("dike_seepage", "sph_corrected", "steady_rate_mismatch", 0.02,
          "dike seepage: SPH steady (inflow and outflow rates within 2%)", op="abs<="),
    Check("dike_seepage", "sph_corrected", "discharge_rel_err_vs_fem", 0.05,
          "dike seepage: corrected SPH discharge within 5% of FEM", op="abs<="),
    Check("dike_seepage", "sph_corrected", "phreatic_mean_dist_dx", 1.0,
          "dike seepage: corrected SPH phreatic line within 1 dx of FEM on average"),
    Check("dike_seepage", "sph_corrected", "phreatic_max_dist_dx", 2.0,
          "dike seepage: corrected SPH phreatic line within 2 dx of FEM everywhere"),
    *[Check("dike_seepage", "sph_corrected", "rel_l2_vs_fem", lim,
            f"dike seepage section {s}: corrected SPH {q} within {lim:.0%} (rel. L2) of FEM", quantity=q, section=str(s))
      for q, lim in (("p", 0.05), ("syy_eff", 0.03), ("syy", 0.02)) for s in (1, 2, 3)],
    *[Check("dike_seepage_transient", "sph_corrected", "phreatic_max_dist_dx", 2.0,
            f"dike seepage transient at {t[1:-2]} t_s: corrected SPH phreatic line within 2 dx of the FEM transient",
            section=t) for t in ("t0.1ts", "t0.25ts", "t0.5ts")],   # dike_seepage_sph.TRANSIENT_FRACTIONS
    # Failure (issue 13)
    Check("slope_griffiths_lane", "fem", "fos", 1.36, "Griffiths & Lane Example 1: FEM FOS >= 1.36", op=">="),
    Check("slope_griffiths_lane", "fem", "fos", 1.42, "Griffiths & Lane Example 1: FEM FOS <= 1.42"),
    Check("slope_griffiths_lane", "fem", "fos_mesh_change", 0.01,
          "Griffiths & Lane Example 1: FEM FOS mesh-converged (change < 0.01 on refinement)", op="abs<="),
    *[Check(c, "sph_corrected", "fos_rel_err_vs_fem", 0.05, f"{c}: corrected SPH FOS within 5% of FEM", op="abs<=")
      for c in ("slope_griffiths_lane", "dike_failure_dry", "dike_failure_seepage")],
    *[Check(c, "sph_corrected", f"slip_exit_{e}_dist_dx", 3.0,
            f"{c}: SPH slip surface exits at the {w} within 3 dx of the FEM band", op="abs<=")
      for c in ("slope_griffiths_lane", "dike_failure_dry") for e, w in (("crest", "crest"), ("toe", "toe"))],
    Check("column_collapse_a0.5", "sph_corrected", "failure_angle_err_deg", 3.0,
          "column collapse a = 0.5: failure surface within 3 deg of 45 + phi/2", op="abs<="),
    Check("column_collapse_a0.5", "sph_corrected", "top_height_change_dx", 1.0,
          "column collapse a = 0.5: the top of the column stays (within 1 dx)", op="abs<="),
    # Dikes (issue 6)
    *[Check(c, "sph_corrected", "rel_l2_vs_fem", 0.02, f"{c} section {s}: corrected SPH syy within 2% (rel. L2) of FEM",
            quantity="syy", section=str(s))
      for c in DIKE_CASES for s in (1, 2, 3)],
    # Dikes (issue 14): the horizontal stress too, and only settled states are compared
    *[Check(c, "sph_corrected", "rel_l2_vs_fem", 0.03, f"{c} section {s}: corrected SPH sxx within 3% (rel. L2) of FEM",
            quantity="sxx", section=str(s))
      for c in DIKE_CASES for s in (1, 2, 3)],
    *[_settled(c, m) for c in DIKE_CASES for m in ("sph_uncorrected", "sph_corrected")],
    # Dike convergence with the spacing (issue 15; optional unit dike_convergence)
    *[Check(f"{c}_convergence", "sph_corrected", "rel_l2_vs_fem_dx0.005", 0.01,
            f"{c} section {s}: corrected SPH syy within 1% (rel. L2) of FEM at dx = 0.005 m",
            quantity="syy", section=str(s)) for c in DIKE_CASES for s in (1, 2, 3)],
    *[Check(f"{c}_convergence", "sph_corrected", "observed_order", 0.5,
            f"{c} section {s}: corrected syy converges with observed order >= 0.5 (0.01 -> 0.005 m)",
            quantity="syy", section=str(s), op=">=") for c in DIKE_CASES for s in (1, 2, 3)],
]


def checks_for(metrics: pd.DataFrame) -> list:
    """CHECKS, plus a settled check for each further SPH model compared on a dike (ablation)."""
    extra = []
    have = {(c.case, c.model) for c in CHECKS if c.metric == "converged"}
    sel = metrics[metrics["case"].isin(DIKE_CASES) & metrics["model"].astype(str).str.startswith("sph_")
                  & (metrics["metric"] == "rel_l2_vs_fem")]
    for case, model in sorted(set(zip(sel["case"], sel["model"]))):
        if (case, model) not in have:
            extra.append(_settled(case, model))
    return CHECKS + extra


def evaluate(metrics: pd.DataFrame) -> pd.DataFrame:
    """One row per check: value (NaN if not measured), limit, status, whether it is shown in
    percent, and the stamp (commit, computed_at; '' if unknown) of the row the value came from."""
    out = []
    stamped = "computed_at" in metrics.columns
    for c in checks_for(metrics):
        sel = (metrics["case"] == c.case) & (metrics["model"] == c.model) & (metrics["metric"] == c.metric)
        if c.quantity is not None:
            sel &= metrics["quantity"] == c.quantity
        if c.section is not None:
            sel &= metrics["section"].astype(str) == c.section
        # a row written as NaN (e.g. no FOS: the body never failed) is measured, and fails its check
        vals = pd.to_numeric(metrics.loc[sel, "value"], errors="coerce")
        commit = computed_at = ""
        if vals.empty:
            value, status = float("nan"), "not run"
        elif vals.isna().all():
            at = vals.index[0]
            value, status = float("nan"), "FAIL"
            if stamped:
                commit, computed_at = str(metrics.at[at, "commit"]), str(metrics.at[at, "computed_at"])
        else:
            vals = vals.dropna()
            at = (vals.abs().idxmax() if c.op == "abs<=" else
                  vals.idxmax() if c.op == "<=" else vals.idxmin())     # the worst row decides
            value = float(vals[at])
            ok = {"<=": value <= c.limit, ">": value > c.limit, ">=": value >= c.limit,
                  "abs<=": abs(value) <= c.limit}[c.op]
            status = "pass" if ok else "FAIL"
            if stamped:
                commit, computed_at = str(metrics.at[at, "commit"]), str(metrics.at[at, "computed_at"])
        out.append({"check": c.what, "value": value, "limit": f"{c.op} {c.limit:g}", "status": status,
                    "percent": c.percent, "limit_value": c.limit, "commit": commit, "computed_at": computed_at})
    return pd.DataFrame(out)
