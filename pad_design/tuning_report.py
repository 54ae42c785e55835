"""The tuning report: the text table and the JSON of a :class:`~pad_design.tuning.TuningResult`.

Formatting only; every number comes from the result (:mod:`pad_design.tuning`).
Non-finite numbers are ``null`` in JSON (:func:`pad_design.io.json_number`).
"""

from __future__ import annotations

import math
from typing import Any

from pad_design import __version__
from pad_design.contact import ContactPoint
from pad_design.io import json_number as _num
from pad_design.verification import SpeedPoint

#: a :class:`pad_design.tuning.TuningResult` (not imported: the tuning layer imports
#: this module, never the reverse)
TuningResult = Any

__all__ = ["report_json", "report_table"]


def _fmt(x: float, spec: str, none: str = "—") -> str:
    return none if x is None or not math.isfinite(x) else format(x, spec)


def _hz(w_rad_s: float) -> float:
    return w_rad_s / (2 * math.pi)


def report_table(result: TuningResult) -> str:
    """The tuning report as text: gains, crossover, margins per speed, pass/fail, worst point."""
    c = result.controller
    d = result.params.drive
    lines = [
        f"pad-design tune: {result.params.name}, {result.controller_label} "
        f"controller, fs {d.sample_rate_hz / 1e3:g} kHz, delay {d.delay_samples} sample(s)",
        f"  Ki        {c.ki_v_per_rad:.6g} V/rad   (per sample Ki·Ts = "
        f"{c.ki_v_per_rad * c.ts_s:.6g} V·s/rad)",
    ]
    if c.kp_v_s_per_rad:
        lines.append(
            f"  Kp        {c.kp_v_s_per_rad:.6g} V·s/rad (Kp/Ki = J/B = "
            f"{c.kp_v_s_per_rad / c.ki_v_per_rad * 1e3:.4g} ms)"
        )
    lines += [
        f"  crossover {result.crossover_hz:.4g} Hz achieved "
        f"(requested {result.bandwidth_hz:g} Hz, "
        f"discrete loop at {result.design_speed_hz:g} Hz electric)",
        f"  plant     J {result.rigid.inertia_kgm2:.4g} kg·m², B {result.rigid.damping_nms:.4g} "
        f"N·m·s, mechanical pole {_hz(result.rigid.mechanical_pole_rad_s):.4g} Hz; x/y "
        f"asymmetry stiffness {result.asymmetry_stiffness_nm_per_rad:.3g} N·m/rad at 2α, "
        f"mesh (transmission error) stiffness up to "
        f"{max((p.mesh_stiffness_nm_per_rad for p in result.points), default=0.0):.3g} "
        "N·m/rad at α",
        *_rigid_lines(result.params),
        "",
        " f_e(Hz)  fc(Hz)  PM(deg)  GM(dB) at(Hz)    Ms   BW(Hz)  DM(ms)  settle(ms)  "
        "OS(%)  Vq_pk(V)  dip(rad/s)  γ_per   ok",
    ]
    for p in result.points:
        m = p.margins
        s, ld = p.step, p.load_step
        lines.append(
            f" {p.f_e_hz:7.4g} {_fmt(_hz(m.crossover_w_rad_s), '7.4g')} "
            f"{_fmt(m.pm_deg, '8.1f')} {_fmt(m.gm_db, '7.1f')} "
            f"{_fmt(_hz(m.gm_w_rad_s), '6.4g'):>6} {m.ms:6.3g} "
            f"{_fmt(_hz(m.bandwidth_w_rad_s), '7.4g')} {_fmt(m.delay_margin_s * 1e3, '7.3g')} "
            f"{_fmt(s.settling_s * 1e3 if s else math.nan, '10.4g'):>10}  "
            f"{_fmt(s.overshoot_pct if s else math.nan, '5.2g'):>5}  "
            f"{_fmt(s.peak_vq_v if s else math.nan, '8.3g'):>8}  "
            f"{_fmt(ld.peak_dip_rad_s if ld else math.nan, '10.3g'):>10}  "
            f"{p.periodic_index:6.3g}  {'yes' if p.passed else 'NO'}"
        )
    lines += _contact_table(result)
    lines += _schedule_table(result)
    lines += _lever_lines(result)
    c1 = 2 * math.pi / (c.counts_per_rev * c.ts_s)
    lines.append(
        f"encoder: one count per sample is {c1:.4g} rad/s of speed; it steps V_q by "
        f"{result.count_ripple_v:.3g} V"
    )
    if not result.encoder_resolves_settling:
        lines.append(
            f"  it is coarser than the 2 % settling band (±{result.settling_band_rad_s:.3g} "
            "rad/s): the speed locks on whole counts per sample for a while, and the "
            "settling on the motor is later than 'settle' (a linear figure)"
        )
    w = result.worst
    lines.append("")
    lines.append(
        f"worst point: {w.f_e_hz:g} Hz electric (PM {_fmt(w.margins.pm_deg, '.1f')}°, "
        f"GM {_fmt(w.margins.gm_db, '.1f')} dB, Ms {w.margins.ms:.3g})"
    )
    cr = result.criteria
    crit = f"PM ≥ {cr.pm_min_deg:g}°, GM ≥ {cr.gm_min_db:g} dB, Ms ≤ {cr.ms_max:g}"
    if result.contact:
        crit += f", contact margin ≥ {result.contact[0].margin_n:g} N"
    if result.load_stiffness:
        crit += f", the lever's speed ripple ≤ {result.speed_band:.0%}"
    if result.passed:
        lines.append(f"result: PASS ({crit} at every speed)")
    else:
        lines.append(f"result: FAIL ({crit}):")
        lines += [f"  - {f}" for f in result.failures]
    return "\n".join(lines) + "\n"


def _lever_lines(result: TuningResult) -> list[str]:
    """The lever: position stiffness against m g L, the ripple (★) and the stiffness check."""
    pts = result.load_stiffness
    if not pts:
        return []
    c = result.controller
    mgl = result.params.load.lever_torque_amplitude_nm
    g = result.rigid.torque_constant_nm_per_v
    worst = max(pts, key=lambda p: p.ripple)
    ok = all(p.passed for p in pts)
    return [
        "",
        f"lever: position stiffness G·Ki {g * c.ki_v_per_rad * 1e3:.3g} mN·m/rad against "
        f"m g L {mgl * 1e3:.3g} mN·m; speed ripple through a turn (first harmonic, "
        f"load_tuning (★)) up to {worst.ripple:.1%} at {worst.f_e_hz:g} Hz electric "
        f"(band {result.speed_band:.0%}); the loop over the lever's stiffness ±m g L at "
        f"every grid speed: {'stable, Ms ' if ok else 'FAILS: '}"
        + (
            f"≤ {max(p.ms for p in pts):.3g}"
            if ok
            else "; ".join(p.failure() for p in pts if not p.passed)[:300]
        ),
    ]


def _rigid_lines(params) -> list[str]:
    """Where the plant's groups came from when a file measured them (params.Rigid)."""
    fixes = params.rigid.fixes()
    if not fixes:
        return []
    groups = ", ".join(f"rigid.{g}" for g in fixes.values())
    return [
        f"  measured  {groups} (override the physical values); the contact margin and the "
        f"free ring also rest on {', '.join(params.rigid_basis())} as the file gives them"
    ]


def _contact_table(result: TuningResult) -> list[str]:
    if not result.contact:
        return []
    c0 = result.contact[0]
    rated = result.contact_rated
    scheduled = result.controller.vd_schedule is not None
    lines = [
        "",
        f"contact over one sample hold (sampled (13a), margin F_N,min ≥ "
        f"{c0.margin_n:g} N), "
        + ("V_d from the schedule (below)" if scheduled else f"V_d {c0.vd_v:g} V")
        + f", design load {c0.load_torque_nm * 1e3:.3g} mN·m"
        + (f", rated {rated[0].load_torque_nm * 1e3:.3g} mN·m" if rated else ""),
        " f_e(Hz)"
        + ("  Vd(V)" if scheduled else "")
        + "  Vq_load(V)  FNmin(N)  margin(N)  margin@Vq_lim(N)  Vd_min(V)"
        + ("  Vd_min_rated(V)" if rated else "")
        + "  ok",
    ]
    for i, cp in enumerate(result.contact):
        row = (
            f" {cp.f_e_hz:7.4g}"
            + (f"  {cp.vd_v:5.2f}" if scheduled else "")
            + f"  {cp.vq_load_v:10.3g}  {cp.fn_min_load_n:8.3g}  "
            f"{cp.margin_load_n:9.3g}  {cp.margin_limit_n:16.3g}  "
            f"{_fmt(cp.vd_min_v, '9.3g', 'none'):>9}"
        )
        if rated:
            row += f"  {_fmt(rated[i].vd_min_v, '15.3g', 'none'):>15}"
        lines.append(row + f"  {'yes' if cp.passed else 'NO'}")
    lost = [cp.f_e_hz for cp in result.contact if cp.margin_load_n < 0]
    if lost:
        lines.append(
            "linear plant: the engaged model (13); at "
            + ", ".join(f"{f:g}" for f in lost)
            + " Hz electric the ring leaves the gear inside the hold under the design "
            "load, where it does not describe the drive"
        )
    return lines


def report_json(result: TuningResult) -> dict[str, Any]:
    """The table plus plant, gains and per-speed margins; SI, the unit named in each key."""
    c = result.controller
    m = result.params.motor

    def point(p: SpeedPoint) -> dict[str, Any]:
        mg = p.margins
        out: dict[str, Any] = {
            "speed_electric_hz": p.f_e_hz,
            "crossover_hz": _num(_hz(mg.crossover_w_rad_s)),
            "phase_margin_deg": _num(mg.pm_deg),
            "phase_margin_at_hz": _num(_hz(mg.pm_w_rad_s)),
            "gain_margin_db": _num(mg.gm_db),
            "gain_margin_at_hz": _num(_hz(mg.gm_w_rad_s)),
            "delay_margin_s": _num(mg.delay_margin_s),
            "max_sensitivity": _num(mg.ms),
            "max_sensitivity_at_hz": _num(_hz(mg.ms_w_rad_s)),
            "closed_loop_bandwidth_hz": _num(_hz(mg.bandwidth_w_rad_s)),
            "stable": p.stable,
            "pole_radius_max": p.pole_radius_max,
            "periodic_small_gain_index": p.periodic_index,
            "mesh_stiffness_nm_per_rad": p.mesh_stiffness_nm_per_rad,
            "gain_crossings": [
                {"f_hz": x.f_hz, "phase_margin_deg": x.margin} for x in mg.gain_crossings
            ],
            "phase_crossings": [
                {"f_hz": x.f_hz, "gain_margin_db": _num(20 * math.log10(x.margin))}
                for x in mg.phase_crossings
            ],
            "passed": p.passed,
            "failures": list(p.failures),
        }
        if p.step:
            out["speed_step"] = {
                "step_rad_s": p.step.step_rad_s,
                "rise_time_s": _num(p.step.rise_s),
                "settling_time_2pct_s": _num(p.step.settling_s),
                "overshoot_pct": p.step.overshoot_pct,
                "peak_vq_v": p.step.peak_vq_v,
                "saturated": p.step.saturated,
            }
        if p.load_step:
            out["load_step"] = {
                "step_nm": p.load_step.step_nm,
                "peak_speed_dip_rad_s": p.load_step.peak_dip_rad_s,
                "recovery_time_s": _num(p.load_step.recovery_s),
            }
        return out

    return {
        "tool": f"pad-design {__version__}",
        "command_line": result.command_line,
        "params_name": result.params.name,
        "params_sha256": result.params.sha256(),
        "controller": {
            "kind": result.controller_kind,
            "ki_v_per_rad": c.ki_v_per_rad,
            "ki_ts_v_s_per_rad": c.ki_v_per_rad * c.ts_s,
            "kp_v_s_per_rad": c.kp_v_s_per_rad,
            "sample_time_s": c.ts_s,
            "delay_samples": c.delay_samples,
            "vq_limit_v": c.vq_limit_v,
            "vd_v": c.vd_v,
        },
        "bandwidth_requested_hz": result.bandwidth_hz,
        "crossover_hz": _num(result.crossover_hz),
        "design_speed_electric_hz": result.design_speed_hz,
        "settling_time_2pct_s": _num(result.settling_s),
        "plant": {
            "inertia_kgm2": result.rigid.inertia_kgm2,
            "damping_nms": result.rigid.damping_nms,
            "torque_constant_nm_per_v": result.rigid.torque_constant_nm_per_v,
            "mechanical_pole_hz": _hz(result.rigid.mechanical_pole_rad_s),
            "bender_f_x_hz": m.f_x_hz,
            "bender_f_y_hz": m.f_y_hz,
            "bender_zeta_x": m.zeta_x,
            "bender_zeta_y": m.zeta_y,
            "asymmetry_stiffness_nm_per_rad": result.asymmetry_stiffness_nm_per_rad,
        },
        "criteria": {
            "phase_margin_min_deg": result.criteria.pm_min_deg,
            "gain_margin_min_db": result.criteria.gm_min_db,
            "max_sensitivity_max": result.criteria.ms_max,
        },
        "passed": result.passed,
        "worst_speed_electric_hz": result.worst.f_e_hz,
        "encoder_count_speed_rad_s": 2 * math.pi / (c.counts_per_rev * c.ts_s),
        "encoder_count_vq_step_v": result.count_ripple_v,
        "settling_band_rad_s": _num(result.settling_band_rad_s),
        "encoder_resolves_settling_band": result.encoder_resolves_settling,
        "contact": [_contact_json(cp) for cp in result.contact],
        "contact_rated_load": [_contact_json(cp) for cp in result.contact_rated],
        "vd_schedule": _schedule_json(result),
        "speed_band": result.speed_band,
        "lever_stiffness": [
            {
                "speed_electric_hz": p.f_e_hz,
                "stiffness_nm_per_rad": p.stiffness_nm_per_rad,
                "stable": p.stable,
                "max_sensitivity": _num(p.ms),
                "speed_ripple": _num(p.ripple),
                "passed": p.passed,
            }
            for p in result.load_stiffness
        ],
        "points": [point(p) for p in result.points],
        "params": result.params.to_dict(),
    }


def _schedule_json(result: TuningResult) -> dict[str, Any] | None:
    """The V_d schedule (its grid and table) and its dense check, or None."""
    sch, chk = result.controller.vd_schedule, result.vd_schedule_check
    if sch is None:
        return None
    scale = float(result.controller.constants["speed_scale"])
    return {
        "speed_step_counts_per_sample": sch.speed_step_counts,
        "speed_nodes_rad_s": [float(x) for x in sch.speeds_rad_s(scale)],
        "vq_nodes_v": [float(x) for x in sch.vq_nodes_v()],
        "vd_table_v": [list(row) for row in sch.table_v],
        "check": None
        if chk is None
        else {
            "passed": chk.passed,
            "margin_n": chk.margin_n,
            "worst_margin_n": _num(chk.worst_margin_n),
            "worst_speed_electric_hz": _num(chk.worst_speed_hz),
            "worst_vq_v": _num(chk.worst_vq_v),
            "points_the_constant_vd_misses": len(chk.capped_short),
            "largest_saving_v": chk.largest_saving_v,
        },
    }


def _schedule_table(result: TuningResult) -> list[str]:
    """The V_d schedule as printed under the contact table."""
    sch, chk = result.controller.vd_schedule, result.vd_schedule_check
    if sch is None:
        return []
    scale = float(result.controller.constants["speed_scale"])
    k = result.controller.gear_ratio
    lines = [
        f"V_d schedule (V), smallest V_d for the contact margin, at most the set-point "
        f"{result.controller.vd_v:g} V; |V_q| (V) across, electric speed (Hz) down:",
        " f_e(Hz) " + "".join(f"{v:6.0f}" for v in sch.vq_nodes_v()),
    ]
    for w, row in zip(sch.speeds_rad_s(scale), sch.table_v, strict=True):
        lines.append(f" {k * w / (2 * math.pi):7.4g} " + "".join(f"{v:6.2f}" for v in row))
    if chk is not None:
        lines.append(
            f"  checked at every count rate and 33 |V_q| to the limit: smallest margin "
            f"{chk.worst_margin_n * 1e3:.3g} mN (asked {chk.margin_n * 1e3:.3g}) where the "
            f"constant V_d keeps it; {len(chk.capped_short)} points the constant misses too; "
            f"up to {chk.largest_saving_v:.3g} V less V_d — " + ("PASS" if chk.passed else "FAIL")
        )
    return lines


def _contact_json(cp: ContactPoint) -> dict[str, Any]:
    return {
        "speed_electric_hz": cp.f_e_hz,
        "load_torque_nm": cp.load_torque_nm,
        "vq_load_v": cp.vq_load_v,
        "normal_force_min_n": cp.fn_min_load_n,
        "engagement_margin_min_n": cp.margin_load_n,
        "vq_limit_v": cp.vq_limit_v,
        "engagement_margin_at_vq_limit_n": cp.margin_limit_n,
        "vd_v": cp.vd_v,
        "vd_min_v": _num(cp.vd_min_v),
        "required_margin_n": cp.margin_n,
        "passed": cp.passed,
    }
