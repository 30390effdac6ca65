<ROOT>
   <!-- etasl_ros_control, velocity mode (RSI_ON #RELATIVE, the thesis's VelCmd variant).
        Copy to C:\KRC\ROBOTER\Config\User\Common\SensorInterface\ -->
   <CONFIG>
      <IP_NUMBER>192.168.1.100</IP_NUMBER>   <!-- the ROS PC on the RSI subnet: edit -->
      <PORT>49152</PORT>                     <!-- = KukaRsiHW bind_port -->
      <SENTYPE>ImFree</SENTYPE>
      <ONLYSEND>FALSE</ONLYSEND>
   </CONFIG>
   <!-- robot -> host: <Rob TYPE="KUKA"><Pos A1..A6/><Vel A1..A6/><Eff A1..A6/><IPOC/></Rob>
        Pos [deg] from AXISACT1, Vel [deg/s] from D1..D6, Eff [Nm] from GEARTORQUE1 (ETHERNET1 In1..In18) -->
   <SEND>
      <ELEMENTS>
         <ELEMENT TAG="Pos.A1" TYPE="DOUBLE" INDX="1" />
         <ELEMENT TAG="Pos.A2" TYPE="DOUBLE" INDX="2" />
         <ELEMENT TAG="Pos.A3" TYPE="DOUBLE" INDX="3" />
         <ELEMENT TAG="Pos.A4" TYPE="DOUBLE" INDX="4" />
         <ELEMENT TAG="Pos.A5" TYPE="DOUBLE" INDX="5" />
         <ELEMENT TAG="Pos.A6" TYPE="DOUBLE" INDX="6" />
         <ELEMENT TAG="Vel.A1" TYPE="DOUBLE" INDX="7" />
         <ELEMENT TAG="Vel.A2" TYPE="DOUBLE" INDX="8" />
         <ELEMENT TAG="Vel.A3" TYPE="DOUBLE" INDX="9" />
         <ELEMENT TAG="Vel.A4" TYPE="DOUBLE" INDX="10" />
         <ELEMENT TAG="Vel.A5" TYPE="DOUBLE" INDX="11" />
         <ELEMENT TAG="Vel.A6" TYPE="DOUBLE" INDX="12" />
         <ELEMENT TAG="Eff.A1" TYPE="DOUBLE" INDX="13" />
         <ELEMENT TAG="Eff.A2" TYPE="DOUBLE" INDX="14" />
         <ELEMENT TAG="Eff.A3" TYPE="DOUBLE" INDX="15" />
         <ELEMENT TAG="Eff.A4" TYPE="DOUBLE" INDX="16" />
         <ELEMENT TAG="Eff.A5" TYPE="DOUBLE" INDX="17" />
         <ELEMENT TAG="Eff.A6" TYPE="DOUBLE" INDX="18" />
      </ELEMENTS>
   </SEND>
   <!-- host -> robot: <Sen Type="ImFree"><VelCmd A1..A6/><IPOC/></Sen>, VelCmd = this cycle's
        increment [deg]. HOLDON="0" (required): a late/missing reply adds 0, so the robot stops.
        HOLDON="1" would repeat the last increment on every missed cycle and keep the robot
        moving while the host is silent (until the Timeout of 100 cycles). -->
   <RECEIVE>
      <ELEMENTS>
         <ELEMENT TAG="VelCmd.A1" TYPE="DOUBLE" INDX="1" HOLDON="0" />
         <ELEMENT TAG="VelCmd.A2" TYPE="DOUBLE" INDX="2" HOLDON="0" />
         <ELEMENT TAG="VelCmd.A3" TYPE="DOUBLE" INDX="3" HOLDON="0" />
         <ELEMENT TAG="VelCmd.A4" TYPE="DOUBLE" INDX="4" HOLDON="0" />
         <ELEMENT TAG="VelCmd.A5" TYPE="DOUBLE" INDX="5" HOLDON="0" />
         <ELEMENT TAG="VelCmd.A6" TYPE="DOUBLE" INDX="6" HOLDON="0" />
      </ELEMENTS>
   </RECEIVE>
</ROOT>
