"""CampaignRow: one text form (runs.csv's cells) that reads back to the same row, malformed
cells refused by column, and rows read back from a real runs.csv equal to those written."""

from __future__ import annotations

import math
import pickle
import re

import pytest

from sfc_pin.campaign.engines import failed_row, run_campaign
from sfc_pin.campaign.row import COLUMNS, IDEAL, STATUSES, CampaignRow
from sfc_pin.campaign.run import RunKey, check_campaign, plan
from sfc_pin.campaign.spec import parse_campaign
from sfc_pin.campaign.store import RUNS_FILE, format_row, open_store, read_rows
from sfc_pin.errors import SettingsError
from tests.test_campaign_support import TINY

#: The header of runs.csv (the columns and their order are part of the file's format).
HEADER = ("run_id,robot,controller,sample,payload,mass_scale,friction_scale,initial_error,"
          "encoder,delay,payload_schedule,model,extra_friction,jitter,drop_rate,"
          "velocity_estimator,status,message,rms_error_rel,rms_error,"
          "max_error,error_unit,peak_torque_ratio,saturated_fraction,wall_s")

KEY = {"run_id": "arm/sfc/000007", "robot": "arm", "controller": "sfc", "sample": 7}
FACTORS = {"payload": 0.6839562227065434, "mass_scale": 1.1, "friction_scale": 1.0,
           "initial_error": 0.1, "encoder": 4096, "delay": 1}
METRICS = {"rms_error_rel": 0.006512974280673792, "rms_error": 0.051216885445990755,
           "max_error": 0.07794007846425556, "error_unit": "rad",
           "peak_torque_ratio": 0.6148829682392485, "saturated_fraction": 0.0}


def _rows() -> list[CampaignRow]:
    """A row of every status: judged ones with metrics (a NaN peak ratio when no torque has
    a finite limit), an ideal encoder, a diverged run without metrics, and a failed run
    whose factors are not known."""
    judged = [CampaignRow(**KEY, **FACTORS, **METRICS, status=status,
                          message="" if status == "ok" else "joint 'elbow' off", wall_s=0.0122)
              for status in ("ok", "degraded", "lost")]
    ideal = CampaignRow(**KEY, **{**FACTORS, "encoder": IDEAL},
                        **{**METRICS, "peak_torque_ratio": math.nan}, status="ok", wall_s=0.5)
    diverged = CampaignRow(**KEY, **FACTORS, status="diverged",
                           message="simulation diverged at t = 0.002 s", wall_s=0.0044)
    failed = CampaignRow(**KEY, status="failed", message="its worker process died")
    return [*judged, ideal, diverged, failed]


def test_the_columns_are_the_fields_in_the_order_of_runs_csv():
    """The fields of a row are the columns of runs.csv, in the file's order."""
    assert ",".join(COLUMNS) == HEADER
    assert STATUSES == ("ok", "degraded", "lost", "diverged", "failed")


@pytest.mark.parametrize("row", _rows(), ids=lambda r: f"{r.status}-{r.encoder}")
def test_a_row_reads_back_from_its_cells(row):
    """from_csv(to_csv()) is the row (NaN metrics included), its cells the same again, and
    a pickled row (what a worker sends) is the row."""
    again = CampaignRow.from_csv(row.to_csv())
    assert again == row and hash(again) == hash(row)
    assert again.to_csv() == row.to_csv()
    assert pickle.loads(pickle.dumps(row)) == row


def test_the_cells_are_the_characters_runs_csv_holds():
    """Floats as repr, integers in decimal, ``ideal``, NaN and None empty, the wall time with
    4 decimals (kept to 0.1 ms), a message on one line."""
    ideal, diverged, failed = _rows()[3:]
    assert format_row(list(ideal.to_csv().values())) == (
        "arm/sfc/000007,arm,sfc,7,0.6839562227065434,1.1,1.0,0.1,ideal,1,,,,,,,ok,,"
        "0.006512974280673792,0.051216885445990755,0.07794007846425556,rad,,0.0,0.5000\n")
    assert diverged.to_csv()["rms_error"] == "" and diverged.to_csv()["encoder"] == "4096"
    assert math.isnan(diverged.rms_error) and diverged.error_unit == ""
    assert list(failed.to_csv().values())[4:10] == [""] * 6 and failed.encoder is None
    row = CampaignRow(**KEY, status="failed", message="two\n  lines", wall_s=1.23456)
    assert row.message == "two lines" and row.wall_s == 1.2346
    assert row.to_csv()["wall_s"] == "1.2346"


def test_rows_that_differ_are_not_equal():
    """NaN-aware equality still tells a missing metric from a number, and ideal from none."""
    ok, ideal, failed = _rows()[0], _rows()[3], _rows()[5]
    assert ok != ideal and ideal != CampaignRow(**{**vars(ideal), "peak_torque_ratio": 1.0})
    assert CampaignRow(**{**vars(failed), "encoder": IDEAL}) != failed


@pytest.mark.parametrize(("column", "text", "fragment"), [
    ("rms_error", "abc", "rms_error is 'abc', not a number"),
    ("payload", "1,5", "payload is '1,5', not a number"),
    ("wall_s", "fast", "wall_s is 'fast', not a number"),
    ("sample", "seven", "sample is 'seven', not an integer"),
    ("encoder", "4096.5", "encoder is '4096.5', not an integer"),
    ("status", "great", "status 'great' is none of ok, degraded, lost, diverged, failed"),
])
def test_a_malformed_cell_is_refused_naming_its_column(column, text, fragment):
    """A number, integer or status that does not read: SettingsError naming the column."""
    cells = {**_rows()[0].to_csv(), column: text}
    with pytest.raises(SettingsError, match=re.escape(fragment)) as caught:
        CampaignRow.from_csv(cells)
    assert caught.value.field == column and caught.value.value == text


def test_a_missing_or_unknown_column_is_refused():
    """Cells without a column, or with one runs.csv does not have, are refused by name."""
    cells = _rows()[0].to_csv()
    with pytest.raises(SettingsError, match="delay: no such cell") as caught:
        CampaignRow.from_csv({c: v for c, v in cells.items() if c != "delay"})
    assert caught.value.field == "delay"
    with pytest.raises(SettingsError, match=r"colour: not a column of runs\.csv"):
        CampaignRow.from_csv({**cells, "colour": "red"})


def test_rows_read_back_from_a_real_runs_csv_are_the_rows_written(tmp_path):
    """A small campaign (runs with an ideal and a real encoder, on plants with a millionth
    of the masses or the nominal ones) and a failed row without metrics, written through the
    store: read_rows gives back exactly those rows, and a malformed line is refused naming
    its line and column."""
    spec = parse_campaign({**TINY, "seed": 5, "robots": ["cicese_arm2"], "runs": 3,
                           "controllers": ["sfc"],
                           "vary": {"mass_scale": {"levels": [1e-6, 1.0]},
                                    "encoder": ["ideal", 4096], "delay": [0, 1]}})
    check_campaign(spec)
    keys = plan(spec)
    store = open_store(tmp_path, spec.to_dict(), {k.run_id for k in keys}, resume=False)
    written: list[CampaignRow] = []

    def sink(rows: list[CampaignRow]) -> None:
        written.extend(rows)
        store.append(rows)

    try:
        run_campaign(spec, keys, sink, jobs=1)
        sink([failed_row(spec, RunKey("cicese_arm2", "ctc", 0), "its worker died", 1.5)])
    finally:
        store.close()
    assert {r.encoder for r in written} == {IDEAL, 4096} and len(written) == 4
    assert written[1].status == "ok" and math.isnan(written[-1].rms_error)
    runs = tmp_path / RUNS_FILE
    assert read_rows(runs) == written
    assert runs.read_text() == HEADER + "\n" + "".join(
        format_row(list(r.to_csv().values())) for r in written)
    lines = runs.read_text().splitlines(keepends=True)
    lines[2] = lines[2].replace(",ok,", ",fine,", 1)
    runs.write_text("".join(lines))
    with pytest.raises(SettingsError, match=r"runs.csv line 3: status 'fine' is none of"):
        read_rows(runs)
