"""Helpers shared by tests."""

import shutil
import subprocess
import sys
from contextlib import contextmanager

import numpy as np

import cooplift as cl


#: A small valid scenario file: two agents squeezing the payload, 0.5 s.
TWO_AGENTS = """
name = "mini"
[simulation]
t_final = 0.5
[[agents]]
attachment = [0.0, -0.15, 0.0]
squeeze = [0.0, 2.0, 0.0]
[[agents]]
attachment = [0.0, 0.15, 0.0]
squeeze = [0.0, -2.0, 0.0]
"""


def cooplift(*args, timeout=600, background=False, **kw):
    """``python -m cooplift ARGS`` in a fresh process of this interpreter, output as text.

    Waits up to ``timeout`` s and returns the CompletedProcess (stdout and stderr captured,
    the exit code not checked); with ``background=True`` returns the running Popen with
    stdout and stderr piped, for the caller to wait for or signal. Other keywords (cwd,
    env, input, ...) go to subprocess."""
    cmd = [sys.executable, "-m", "cooplift", *map(str, args)]
    if background:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                **kw)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False,
                          **kw)


CHROMEDRIVER = shutil.which("chromedriver")
CHROMIUM = shutil.which("chromium")


@contextmanager
def chromium(width=1200, height=900):
    """A Selenium driver of Debian's headless Chromium (scripts/setup-test.sh), with the
    browser's console log kept (``driver.get_log("browser")``) and software WebGL (plotly's
    3D scenes); quit on leaving."""
    from selenium import webdriver  # noqa: PLC0415
    from selenium.webdriver.chrome.service import Service  # noqa: PLC0415

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 f"--window-size={width},{height}", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    try:
        yield driver
    finally:
        driver.quit()


def constant_setpoints(sc, v_d=(5.0, 0.0, 0.0)):
    """A variant with constant v^d and setpoints: the setting of Theorem 3.1 / 4.1 / 4.2."""
    squeeze = {f"agents[{i}].squeeze": [{"value": a.squeeze[0].value}] if a.squeeze else []
               for i, a in enumerate(sc.agents)}
    return cl.variant(sc, {"control.velocity": [{"value": list(v_d)}],
                           "control.setpoint_shape": [{"value": [1.0, 0.0, 0.0]}], **squeeze})


def claims_not_holding(claims):
    """(name, measured, status) of each claim of a run's summary that neither passes nor is a
    documented thesis erratum (status "erratum": the thesis claim fails as the scenario says;
    an erratum claim that holds has status "fail")."""
    return [(c["name"], c["measured"], c["status"]) for c in claims
            if c["status"] not in ("pass", "erratum")]


def max_rel_increase(V):
    """Largest increase of a series between samples, relative to its initial value."""
    return float(np.diff(V).max() / V[0])


def team(n, graph=None, contact=None, loop="ideal", t_final=20.0, law="consensus",
         dt=0.002, output_dt=0.01, constant=True):
    """A scenario document for n agents evenly around a 0.15 m payload, each pushing inward
    with 2 N (the squeeze forces cancel), unknown mass, estimates spread over [0.1, 1.2] kg."""
    ramp = {} if constant else {"law": "ramp", "tau": 1.0}
    agents = []
    for i in range(n):
        a = 2 * np.pi * i / n
        u = np.array([np.cos(a), np.sin(a), 0.0])
        agents.append({"attachment": (0.15 * u).tolist(),
                       "squeeze": [{"value": (-2.0 * u).round(15).tolist(), **ramp}],
                       "mass_estimate": float(np.linspace(0.1, 1.2, n)[i])})
    doc = {"name": f"team-{n}", "simulation": {"t_final": t_final, "dt": dt, "output_dt": output_dt},
           "payload": {"mass": 1.5},
           "control": {"law": law, "Gamma": [10, 10, 25],
                       "velocity": [{"value": [1.0, 0.5, 0.0], **ramp}],
                       "setpoint_shape": [{"value": [1.0, 0.0, 0.0], **ramp}],
                       "estimation": {"gain": 1.0, **({"graph": graph} if graph else {})}},
           "attitude": {"loop": loop}, "agents": agents}
    if contact:
        doc["contact"] = contact
    # exact cancellation of the squeeze sums despite rounding
    total = np.sum([a["squeeze"][0]["value"] for a in agents], axis=0)
    agents[-1]["squeeze"][0]["value"] = (np.array(agents[-1]["squeeze"][0]["value"]) - total).tolist()
    return cl.from_dict(doc)


def ring(n):
    return {"edges": [[i + 1, (i + 1) % n + 1] for i in range(n)]}


def path(n):
    return {"edges": [[i + 1, i + 2] for i in range(n - 1)]}


def star(n):
    return {"edges": [[1, i + 1] for i in range(1, n)]}
