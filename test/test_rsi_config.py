"""The robot-side RSI configuration shipped in config/kuka/ is consistent for both modes."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

KUKA = Path(__file__).resolve().parents[1] / "config" / "kuka"
MODES = {"position": ("RSI_EthernetConfig.xml", "1", "AK", "#ABSOLUTE"),
         "velocity": ("RSI_EthernetConfig_relative.xml", "0", "VelCmd", "#RELATIVE")}


@pytest.mark.parametrize("mode", MODES)
def test_context_ethernet_config_and_krl_agree(mode):
    eth_file, holdon, tag, corr = MODES[mode]
    d = KUKA / mode
    ctx = ET.parse(d / f"etasl_rsi_{mode}.rsi.xml").getroot()
    objs = {o.get("ObjID"): o for o in ctx.iter("RSIObject")}
    params = {(oid, p.get("Name")): p.get("ParamValue") for oid, o in objs.items() for p in o.iter("Parameter")}
    assert params[("ETHERNET1", "ConfigFile")] == eth_file
    assert params[("ETHERNET1", "Timeout")] == "100"
    for i in range(1, 7):
        assert params[("AXISCORR1", f"LowerLimA{i}")] == "-90.0"
        assert params[("AXISCORR1", f"UpperLimA{i}")] == "90.0"
        assert params[("AXISCORRMON1", f"MaxA{i}")] == "90.0"
    corr_in = {(i.get("InIdx"), i.get("OutObjID"), i.get("OutIdx")) for i in objs["AXISCORR1"].iter("Input")}
    assert corr_in == {(str(i), "ETHERNET1", str(i)) for i in range(1, 7)}
    # every object the context wires from exists
    for o in objs.values():
        for i in o.iter("Input"):
            assert i.get("OutObjID") in objs

    eth = ET.parse(d / eth_file).getroot()
    assert eth.findtext("CONFIG/PORT") == "49152" and eth.findtext("CONFIG/SENTYPE") == "ImFree"
    recv = list(eth.iter("RECEIVE"))[0].iter("ELEMENT")
    recv = [(e.get("TAG"), e.get("INDX"), e.get("HOLDON")) for e in recv]
    assert recv == [(f"{tag}.A{i}", str(i), holdon) for i in range(1, 7)]
    send = [e.get("TAG") for e in list(eth.iter("SEND"))[0].iter("ELEMENT")]
    if mode == "position":
        assert send == ["DEF_RIst", "DEF_RSol", "DEF_AIPos", "DEF_ASPos", "DEF_Delay"]
    else:
        assert send == [f"{k}.A{i}" for k in ("Pos", "Vel", "Eff") for i in range(1, 7)]
        eth_in = {int(i.get("InIdx")) for i in objs["ETHERNET1"].iter("Input")}
        assert eth_in == set(range(1, 19))

    src = (d / f"etasl_rsi_{mode}.src").read_text()
    assert f'RSI_CREATE("etasl_rsi_{mode}.rsi"' in src and f"RSI_ON({corr})" in src
    assert "RSI_MOVECORR()" in src and "LOAD_DATA[1] = ETASL_LOAD" in src
    dat = (d / f"etasl_rsi_{mode}.dat").read_text()
    assert "DECL LOAD ETASL_LOAD=" in dat and "DECL E6AXIS ETASL_START=" in dat
    for f in (f"etasl_rsi_{mode}.rsi", f"etasl_rsi_{mode}.rsi.diagram"):
        ET.parse(d / f)
