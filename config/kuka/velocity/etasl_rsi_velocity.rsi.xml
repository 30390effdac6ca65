<?xml version="1.0" encoding="UTF-8" standalone="yes"?>
<RSIObjects xsi:noNamespaceSchemaLocation="/Roboter/Config/System/Common/Schemes/RSIContext.xsd" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
  <!-- measured axis angles [deg] -->
  <RSIObject ObjType="AXISACT" ObjTypeID="32" ObjID="AXISACT1">
    <Parameters>
      <Parameter Name="Type" ParamID="1" ParamValue="0" />
    </Parameters>
  </RSIObject>
  <!-- gear torques [Nm] -->
  <RSIObject ObjType="GEARTORQUE" ObjTypeID="46" ObjID="GEARTORQUE1">
    <Parameters>
      <Parameter Name="Type" ParamID="1" ParamValue="0" />
    </Parameters>
  </RSIObject>
  <!-- axis velocity A1 [deg/s]: derivative of the measured angle (verify ObjTypeID in RSIVisual) -->
  <RSIObject ObjType="D" ObjTypeID="4" ObjID="D1">
    <Inputs>
      <Input InIdx="1" OutObjID="AXISACT1" OutIdx="1" />
    </Inputs>
    <Parameters>
      <Parameter Name="Td" ParamID="1" ParamValue="1.0" />
    </Parameters>
  </RSIObject>
  <!-- axis velocity A2 [deg/s]: derivative of the measured angle (verify ObjTypeID in RSIVisual) -->
  <RSIObject ObjType="D" ObjTypeID="4" ObjID="D2">
    <Inputs>
      <Input InIdx="1" OutObjID="AXISACT1" OutIdx="2" />
    </Inputs>
    <Parameters>
      <Parameter Name="Td" ParamID="1" ParamValue="1.0" />
    </Parameters>
  </RSIObject>
  <!-- axis velocity A3 [deg/s]: derivative of the measured angle (verify ObjTypeID in RSIVisual) -->
  <RSIObject ObjType="D" ObjTypeID="4" ObjID="D3">
    <Inputs>
      <Input InIdx="1" OutObjID="AXISACT1" OutIdx="3" />
    </Inputs>
    <Parameters>
      <Parameter Name="Td" ParamID="1" ParamValue="1.0" />
    </Parameters>
  </RSIObject>
  <!-- axis velocity A4 [deg/s]: derivative of the measured angle (verify ObjTypeID in RSIVisual) -->
  <RSIObject ObjType="D" ObjTypeID="4" ObjID="D4">
    <Inputs>
      <Input InIdx="1" OutObjID="AXISACT1" OutIdx="4" />
    </Inputs>
    <Parameters>
      <Parameter Name="Td" ParamID="1" ParamValue="1.0" />
    </Parameters>
  </RSIObject>
  <!-- axis velocity A5 [deg/s]: derivative of the measured angle (verify ObjTypeID in RSIVisual) -->
  <RSIObject ObjType="D" ObjTypeID="4" ObjID="D5">
    <Inputs>
      <Input InIdx="1" OutObjID="AXISACT1" OutIdx="5" />
    </Inputs>
    <Parameters>
      <Parameter Name="Td" ParamID="1" ParamValue="1.0" />
    </Parameters>
  </RSIObject>
  <!-- axis velocity A6 [deg/s]: derivative of the measured angle (verify ObjTypeID in RSIVisual) -->
  <RSIObject ObjType="D" ObjTypeID="4" ObjID="D6">
    <Inputs>
      <Input InIdx="1" OutObjID="AXISACT1" OutIdx="6" />
    </Inputs>
    <Parameters>
      <Parameter Name="Td" ParamID="1" ParamValue="1.0" />
    </Parameters>
  </RSIObject>
  <!-- correction per axis, clamped to +-90 deg from the start pose -->
  <RSIObject ObjType="AXISCORR" ObjTypeID="33" ObjID="AXISCORR1">
    <Inputs>
      <Input InIdx="1" OutObjID="ETHERNET1" OutIdx="1" />
      <Input InIdx="2" OutObjID="ETHERNET1" OutIdx="2" />
      <Input InIdx="3" OutObjID="ETHERNET1" OutIdx="3" />
      <Input InIdx="4" OutObjID="ETHERNET1" OutIdx="4" />
      <Input InIdx="5" OutObjID="ETHERNET1" OutIdx="5" />
      <Input InIdx="6" OutObjID="ETHERNET1" OutIdx="6" />
    </Inputs>
    <Parameters>
      <Parameter Name="LowerLimA1" ParamID="1" ParamValue="-90.0" />
      <Parameter Name="LowerLimA2" ParamID="2" ParamValue="-90.0" />
      <Parameter Name="LowerLimA3" ParamID="3" ParamValue="-90.0" />
      <Parameter Name="LowerLimA4" ParamID="4" ParamValue="-90.0" />
      <Parameter Name="LowerLimA5" ParamID="5" ParamValue="-90.0" />
      <Parameter Name="LowerLimA6" ParamID="6" ParamValue="-90.0" />
      <Parameter Name="UpperLimA1" ParamID="13" ParamValue="90.0" />
      <Parameter Name="UpperLimA2" ParamID="14" ParamValue="90.0" />
      <Parameter Name="UpperLimA3" ParamID="15" ParamValue="90.0" />
      <Parameter Name="UpperLimA4" ParamID="16" ParamValue="90.0" />
      <Parameter Name="UpperLimA5" ParamID="17" ParamValue="90.0" />
      <Parameter Name="UpperLimA6" ParamID="18" ParamValue="90.0" />
    </Parameters>
  </RSIObject>
  <RSIObject ObjType="ETHERNET" ObjTypeID="64" ObjID="ETHERNET1">
    <Inputs>
      <Input InIdx="1" OutObjID="AXISACT1" OutIdx="1" />
      <Input InIdx="2" OutObjID="AXISACT1" OutIdx="2" />
      <Input InIdx="3" OutObjID="AXISACT1" OutIdx="3" />
      <Input InIdx="4" OutObjID="AXISACT1" OutIdx="4" />
      <Input InIdx="5" OutObjID="AXISACT1" OutIdx="5" />
      <Input InIdx="6" OutObjID="AXISACT1" OutIdx="6" />
      <Input InIdx="7" OutObjID="D1" OutIdx="1" />
      <Input InIdx="8" OutObjID="D2" OutIdx="1" />
      <Input InIdx="9" OutObjID="D3" OutIdx="1" />
      <Input InIdx="10" OutObjID="D4" OutIdx="1" />
      <Input InIdx="11" OutObjID="D5" OutIdx="1" />
      <Input InIdx="12" OutObjID="D6" OutIdx="1" />
      <Input InIdx="13" OutObjID="GEARTORQUE1" OutIdx="1" />
      <Input InIdx="14" OutObjID="GEARTORQUE1" OutIdx="2" />
      <Input InIdx="15" OutObjID="GEARTORQUE1" OutIdx="3" />
      <Input InIdx="16" OutObjID="GEARTORQUE1" OutIdx="4" />
      <Input InIdx="17" OutObjID="GEARTORQUE1" OutIdx="5" />
      <Input InIdx="18" OutObjID="GEARTORQUE1" OutIdx="6" />
    </Inputs>
    <Parameters>
      <Parameter Name="ConfigFile" ParamID="1" ParamValue="RSI_EthernetConfig_relative.xml" IsRuntime="false" />
      <!-- late or missing host replies (cumulative) before RSI stops: 100 x 4 ms
           (ParamID 1 as in the stock kuka_experimental context that runs on KR C4s) -->
      <Parameter Name="Timeout" ParamID="1" ParamValue="100" />
      <!-- $FLAG[1] is TRUE while the connection is interrupted -->
      <Parameter Name="Flag" ParamID="4" ParamValue="1" />
      <Parameter Name="Precision" ParamID="8" ParamValue="4" />
    </Parameters>
  </RSIObject>
  <!-- stops RSI when the overall correction leaves +-90 deg -->
  <RSIObject ObjType="AXISCORRMON" ObjTypeID="82" ObjID="AXISCORRMON1">
    <Parameters>
      <Parameter Name="MaxA1" ParamID="1" ParamValue="90.0" />
      <Parameter Name="MaxA2" ParamID="2" ParamValue="90.0" />
      <Parameter Name="MaxA3" ParamID="3" ParamValue="90.0" />
      <Parameter Name="MaxA4" ParamID="4" ParamValue="90.0" />
      <Parameter Name="MaxA5" ParamID="5" ParamValue="90.0" />
      <Parameter Name="MaxA6" ParamID="6" ParamValue="90.0" />
      <Parameter Name="MaxE1" ParamID="7" ParamValue="6.0" />
      <Parameter Name="MaxE2" ParamID="8" ParamValue="6.0" />
      <Parameter Name="MaxE3" ParamID="9" ParamValue="6.0" />
      <Parameter Name="MaxE4" ParamID="10" ParamValue="6.0" />
      <Parameter Name="MaxE5" ParamID="11" ParamValue="6.0" />
      <Parameter Name="MaxE6" ParamID="12" ParamValue="6.0" />
    </Parameters>
  </RSIObject>
</RSIObjects>
