"""`cluster/grafana/rl_tp_grafana_dashboard.json`: one panel per TP gauge, in the layout of Ray's own dashboards.

The dashboard is read as Grafana reads it (JSON); nothing here needs Ray running, Prometheus
or Grafana. The sample below is a line the node's metrics endpoint served on this project's
machine (2026-12-17, a PPO-TP study, `ray get-auth-token` for the bearer token); the panels'
queries must select it, under its served name, by the labels it carries.
"""

import json
import re
from pathlib import Path

import pytest
import ray

from rl_tp.recording.metrics import TP_METRICS

REPO = Path(__file__).resolve().parents[2]
DASHBOARD = json.loads((REPO / "cluster" / "grafana" / "rl_tp_grafana_dashboard.json").read_text())
RAY_BASE = json.loads(
    (
        Path(ray.__file__).parent
        / "dashboard"
        / "modules"
        / "metrics"
        / "dashboards"
        / "default_grafana_dashboard_base.json"
    ).read_text()
)
SERVED = (
    'ray_rl_tp_tp_loss_1{Component="core_worker",NodeAddress="192.0.2.2",'
    'SessionName="session_2026-12-17_11-26-49_023001_11236",Version="2.61.0",'
    'WorkerId="01000000ffffffffffffffffffffffffffffffffffffffffffffffff",module="default_policy",'
    'trial="PPO_CartPole-v1_ca4ea_00000"} 0.09988279640674591'
)
"""A served sample; Prometheus adds `instance` (the scraped node) when it stores it."""

SELECTOR = re.compile(r'\{__name__=~"(?P<name>[^"]+)",(?P<matchers>[^}]*)\}')
MATCHER = re.compile(r'(?P<label>\w+)=~"(?P<value>[^"]*)"')


def panel_for(metric: str) -> dict:
    """The one panel whose query selects `ray_rl_tp_<metric>_1`."""
    (panel,) = [
        p
        for p in DASHBOARD["panels"]
        if re.fullmatch(SELECTOR.search(p["targets"][0]["expr"])["name"], f"ray_rl_tp_{metric}_1")
    ]
    return panel


@pytest.mark.parametrize("metric", TP_METRICS)
def test_each_tp_gauge_has_one_panel_that_selects_its_served_name_and_no_other(metric):
    panel = panel_for(metric)
    (target,) = panel["targets"]
    name = SELECTOR.search(target["expr"])["name"]
    # The name as this install serves it, and without the exporter's unit suffix (as Ray documents it).
    assert re.fullmatch(name, f"ray_rl_tp_{metric}_1") and re.fullmatch(name, f"ray_rl_tp_{metric}")
    assert not any(re.fullmatch(name, f"ray_rl_tp_{other}_1") for other in TP_METRICS if other != metric)
    # One line per trial and module, the gauge's two tags.
    assert target["expr"].endswith(" by (trial, module)") and target["legendFormat"] == "{{trial}} {{module}}"
    assert panel["datasource"] == "${datasource}" and panel["type"] == "graph"


def test_the_panels_select_the_sample_the_endpoint_served():
    """With every variable at `All` (the default), each query's matchers select the served line."""
    name, labels = SERVED.split("{", 1)
    served = dict(re.findall(r'(\w+)="([^"]*)"', labels.rsplit("}", 1)[0])) | {"instance": "192.0.2.2:43109"}
    all_values = {f"${v['name']}": v.get("allValue") for v in DASHBOARD["templating"]["list"]}
    for metric in TP_METRICS:
        selector = SELECTOR.search(panel_for(metric)["targets"][0]["expr"])
        assert re.fullmatch(selector["name"], name.replace("tp_loss", metric))
        matchers = MATCHER.findall(selector["matchers"])
        assert {label for label, _ in matchers} == {"SessionName", "trial", "instance"}
        for label, value in matchers:
            assert re.fullmatch(all_values[value], served[label]), (metric, label, value)


def test_the_variables_the_queries_use_are_defined_on_the_tp_gauge_itself():
    defined = {v["name"]: v for v in DASHBOARD["templating"]["list"]}
    used = set(re.findall(r"\$(\w+)", json.dumps([p["targets"] for p in DASHBOARD["panels"]])))
    assert used == {"SessionName", "Trial", "Instance"} and used < set(defined)
    assert defined["datasource"]["query"] == "prometheus"
    # Ray's own variables read a node metric whose served name carries the suffix too; these read the TP loss.
    for name in used:
        assert defined[name]["query"]["query"].startswith('label_values({__name__=~"ray_rl_tp_tp_loss(_1)?"')


def test_the_layout_is_that_of_rays_own_dashboards():
    assert set(DASHBOARD) == set(RAY_BASE) | {"description"}
    assert DASHBOARD["schemaVersion"] == RAY_BASE["schemaVersion"]
    assert DASHBOARD["uid"] == "rlTpDashboard" and DASHBOARD["title"] == "rl-tp: Terminal Prediction"
    assert {v["name"] for v in RAY_BASE["templating"]["list"]} >= {"datasource", "SessionName", "Instance"}
    # Ray's grid: 24 columns, two 12-wide panels per row, 8 high, no overlaps.
    cells = set()
    for panel in DASHBOARD["panels"]:
        grid = panel["gridPos"]
        assert (grid["w"], grid["h"]) == (12, 8) and grid["x"] in (0, 12)
        covered = {
            (x, y) for x in range(grid["x"], grid["x"] + grid["w"]) for y in range(grid["y"], grid["y"] + grid["h"])
        }
        assert not covered & cells, panel["title"]
        cells |= covered
    assert len({p["id"] for p in DASHBOARD["panels"]}) == len(DASHBOARD["panels"]) == len(TP_METRICS)
