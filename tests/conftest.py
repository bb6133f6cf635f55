"""Shared fixture: a small synthetic result dataset following the result schema (format 1)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr


def _build_synthetic_result() -> xr.Dataset:
    """50 samples, 12 phi bins, 2 faces, 8x8 field, 2 snapshots of 30 grains, circle outline."""
    rng = np.random.default_rng(2013)
    n_t, n_phi, n_snap, n_grain = 50, 12, 2, 30
    speed, sample_dt, radius_i = 0.617, 0.01, 0.02
    time = sample_dt * np.arange(1, n_t + 1)
    in_average = (np.arange(n_t) >= 10).astype(np.int8)
    drag_top = 1.0 + 0.1 * rng.standard_normal(n_t)
    drag_bottom = 1.5 + 0.1 * rng.standard_normal(n_t)
    lift_top = -0.8 + 0.1 * rng.standard_normal(n_t)
    lift_bottom = 1.0 + 0.1 * rng.standard_normal(n_t)
    contacts_top = rng.uniform(2.0, 4.0, n_t)
    contacts_bottom = rng.uniform(3.0, 5.0, n_t)

    phi = -np.pi + (np.arange(n_phi) + 0.5) * (2.0 * np.pi / n_phi)
    shape = np.exp(-(phi**2))  # forces peaked at the leading point
    profile_drag = shape * (0.4 + 0.02 * rng.standard_normal((n_t, 1)))
    profile_lift = np.sin(phi) * shape * (0.2 + 0.02 * rng.standard_normal((n_t, 1)))
    profile_contacts = (shape + 0.1) * rng.uniform(0.5, 1.0, (n_t, 1))

    field_x = np.linspace(-0.07, 0.07, 8)
    field_y = np.linspace(-0.07, 0.07, 8)
    fx, fy = np.meshgrid(field_x, field_y)
    inside = np.hypot(fx, fy) < radius_i
    density = np.where(inside, 0.0, 6.0e4 * (1.0 + 0.1 * rng.standard_normal(fx.shape)))
    area_fraction = np.where(inside, 0.0, 0.8)
    vx = np.where(inside, np.nan, speed * np.exp(-np.hypot(fx, fy) / 0.03))
    vy = np.where(inside, np.nan, 0.1 * speed * np.sign(fy))

    grain_radius = np.where(np.arange(n_grain) % 2 == 0, 0.0015, 0.0017)
    snap_time = np.array([0.2, 0.5])
    snap_ix = 0.1 + speed * snap_time
    snap_iy = np.full(n_snap, 0.12)
    grain_x = snap_ix[:, None] + rng.uniform(-0.08, 0.08, (n_snap, n_grain))
    grain_y = rng.uniform(0.0, 0.2, (n_snap, n_grain))
    outline_angle = np.linspace(0.0, 2.0 * np.pi, 33)

    def var(dims: tuple[str, ...], data: np.ndarray, units: str) -> xr.Variable:
        return xr.Variable(dims, data, attrs={"units": units})

    t, s, g = ("time",), ("snapshot",), ("snapshot", "grain")
    data_vars = {
        "displacement": var(t, speed * time, "m"),
        "drag": var(t, drag_top + drag_bottom, "N"),
        "lift": var(t, lift_top + lift_bottom, "N"),
        "drag_top": var(t, drag_top, "N"),
        "drag_bottom": var(t, drag_bottom, "N"),
        "lift_top": var(t, lift_top, "N"),
        "lift_bottom": var(t, lift_bottom, "N"),
        "contacts": var(t, contacts_top + contacts_bottom, "1"),
        "contacts_top": var(t, contacts_top, "1"),
        "contacts_bottom": var(t, contacts_bottom, "1"),
        "face_drag": var(("time", "face"), np.stack([drag_top, drag_bottom], axis=1), "N"),
        "face_lift": var(("time", "face"), np.stack([lift_top, lift_bottom], axis=1), "N"),
        "face_contacts": var(
            ("time", "face"), np.stack([contacts_top, contacts_bottom], axis=1), "1"
        ),
        "profile_drag": var(("time", "phi"), profile_drag, "N"),
        "profile_lift": var(("time", "phi"), profile_lift, "N"),
        "profile_contacts": var(("time", "phi"), profile_contacts, "1"),
        "in_average": var(t, in_average, "1"),
        "field_number_density": var(("field_y", "field_x"), density, "m-2"),
        "field_area_fraction": var(("field_y", "field_x"), area_fraction, "1"),
        "field_vx": var(("field_y", "field_x"), vx, "m s-1"),
        "field_vy": var(("field_y", "field_x"), vy, "m s-1"),
        "snapshot_time": var(s, snap_time, "s"),
        "snapshot_intruder_x": var(s, snap_ix, "m"),
        "snapshot_intruder_y": var(s, snap_iy, "m"),
        "grain_x": var(g, grain_x, "m"),
        "grain_y": var(g, grain_y, "m"),
        "grain_vx": var(g, rng.normal(0.0, 0.1, (n_snap, n_grain)), "m s-1"),
        "grain_vy": var(g, rng.normal(0.0, 0.1, (n_snap, n_grain)), "m s-1"),
        "grain_spin": var(g, rng.normal(0.0, 5.0, (n_snap, n_grain)), "rad s-1"),
        "grain_force": var(g, rng.exponential(0.05, (n_snap, n_grain)), "N"),
        "grain_radius": var(("grain",), grain_radius, "m"),
        "intruder_outline_x": var(("outline_point",), radius_i * np.cos(outline_angle), "m"),
        "intruder_outline_y": var(("outline_point",), radius_i * np.sin(outline_angle), "m"),
    }
    coords = {
        "time": var(t, time, "s"),
        "phi": var(("phi",), phi, "rad"),
        "face": ("face", np.array(["curved", "flat"])),
        "field_x": var(("field_x",), field_x, "m"),
        "field_y": var(("field_y",), field_y, "m"),
    }
    used = in_average == 1
    drag = drag_top + drag_bottom
    lift = lift_top + lift_bottom
    attrs = {
        "graindrag_version": "0.1.0",
        "format_version": 1,
        "drag_mean": float(drag[used].mean()),
        "drag_sem": float(drag[used].std(ddof=1) / np.sqrt(used.sum())),
        "lift_mean": float(lift[used].mean()),
        "lift_sem": float(lift[used].std(ddof=1) / np.sqrt(used.sum())),
        "lift_top_mean": float(lift_top[used].mean()),
        "lift_bottom_mean": float(lift_bottom[used].mean()),
        "contacts_mean": float((contacts_top + contacts_bottom)[used].mean()),
        "speed": speed,
        "depth": 0.075,
        "dt": 1.0e-5,
        "steps": 50_000,
        "shape": "circle",
        "field_samples": 40,
        "config.intruder.shape": "circle",
        "config.intruder.diameter": 2.0 * radius_i,
        "config.container.width": 1.0,
        "config.bed.height": 0.2,
        "config.numerics.seed": 7,
    }
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


@pytest.fixture
def synthetic_result() -> xr.Dataset:
    """A fresh small result dataset (the schema of one run) for io, export and plotting tests."""
    return _build_synthetic_result()
