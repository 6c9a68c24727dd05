<?xml version="1.0" encoding="UTF-8"?>
<!-- Lanes spread to the right (south) of each edge line, so mainline lanes keep the same
     y positions when a lane is added/dropped on the right; ramp shapes end/start 10.5 m south
     of the node so that the ramp lane lines up with the added lane 0. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="main_in"  from="W" to="A" type="hw3"/>
    <edge id="ramp_on"  from="R" to="A" type="ramp"
          shape="-200.0,-55.0 -150.0,-40.0 -100.0,-26.0 -60.0,-17.5 -30.0,-12.5 0.0,-10.5"/>
    <edge id="merge"    from="A" to="B" type="hw4"/>  <!-- lane 0 = acceleration lane, ends at B -->
    <edge id="weave"    from="B" to="C" type="hw3"/>
    <edge id="diverge"  from="C" to="D" type="hw4"/>  <!-- lane 0 = deceleration lane -> off-ramp only -->
    <edge id="main_out" from="D" to="E" type="hw3"/>
    <edge id="ramp_off" from="D" to="X" type="ramp"
          shape="400.0,-10.5 430.0,-12.5 460.0,-17.5 500.0,-26.0 540.0,-40.0 580.0,-55.0"/>
</edges>
