<ROOT>
   <!-- etasl_ros_control, position mode (RSI_ON #ABSOLUTE, stock kuka_experimental protocol).
        Copy to C:\KRC\ROBOTER\Config\User\Common\SensorInterface\ -->
   <CONFIG>
      <IP_NUMBER>192.168.1.100</IP_NUMBER>   <!-- the ROS PC on the RSI subnet: edit -->
      <PORT>49152</PORT>                     <!-- = KukaRsiHW bind_port -->
      <SENTYPE>ImFree</SENTYPE>              <!-- echoed in <Sen Type="ImFree"> -->
      <ONLYSEND>FALSE</ONLYSEND>             <!-- the robot waits for a reply every cycle -->
   </CONFIG>
   <!-- robot -> host: <Rob TYPE="KUKA"><RIst/><RSol/><AIPos/><ASPos/><Delay/><IPOC/></Rob>
        (axis values in deg, Cartesian in mm/deg; Delay D counts late replies) -->
   <SEND>
      <ELEMENTS>
         <ELEMENT TAG="DEF_RIst" TYPE="DOUBLE" INDX="INTERNAL" />
         <ELEMENT TAG="DEF_RSol" TYPE="DOUBLE" INDX="INTERNAL" />
         <ELEMENT TAG="DEF_AIPos" TYPE="DOUBLE" INDX="INTERNAL" />
         <ELEMENT TAG="DEF_ASPos" TYPE="DOUBLE" INDX="INTERNAL" />
         <ELEMENT TAG="DEF_Delay" TYPE="LONG" INDX="INTERNAL" />
      </ELEMENTS>
   </SEND>
   <!-- host -> robot: <Sen Type="ImFree"><AK A1..A6/><IPOC/></Sen>, AK = absolute correction [deg]
        from ASPos at RSI_ON. HOLDON="1": a late/missing reply keeps the last AK (the robot holds
        its position). HOLDON="0" would fall back to AK = 0, i.e. jump back to the start pose. -->
   <RECEIVE>
      <ELEMENTS>
         <ELEMENT TAG="AK.A1" TYPE="DOUBLE" INDX="1" HOLDON="1" />
         <ELEMENT TAG="AK.A2" TYPE="DOUBLE" INDX="2" HOLDON="1" />
         <ELEMENT TAG="AK.A3" TYPE="DOUBLE" INDX="3" HOLDON="1" />
         <ELEMENT TAG="AK.A4" TYPE="DOUBLE" INDX="4" HOLDON="1" />
         <ELEMENT TAG="AK.A5" TYPE="DOUBLE" INDX="5" HOLDON="1" />
         <ELEMENT TAG="AK.A6" TYPE="DOUBLE" INDX="6" HOLDON="1" />
      </ELEMENTS>
   </RECEIVE>
</ROOT>
