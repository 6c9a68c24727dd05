<?xml version="1.0" encoding="UTF-8"?>
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <!-- A: ramp feeds the acceleration lane, mainline lanes shift to 1..3 -->
    <connection from="ramp_on" to="merge" fromLane="0" toLane="0"/>
    <connection from="main_in" to="merge" fromLane="0" toLane="1"/>
    <connection from="main_in" to="merge" fromLane="1" toLane="2"/>
    <connection from="main_in" to="merge" fromLane="2" toLane="3"/>
    <!-- B: acceleration lane ends (no successor: ramp traffic must change left) -->
    <connection from="merge" to="weave" fromLane="1" toLane="0"/>
    <connection from="merge" to="weave" fromLane="2" toLane="1"/>
    <connection from="merge" to="weave" fromLane="3" toLane="2"/>
    <!-- C: deceleration lane opens on the right -->
    <connection from="weave" to="diverge" fromLane="0" toLane="0"/>
    <connection from="weave" to="diverge" fromLane="0" toLane="1"/>
    <connection from="weave" to="diverge" fromLane="1" toLane="2"/>
    <connection from="weave" to="diverge" fromLane="2" toLane="3"/>
    <!-- D: lane 0 leaves on the off-ramp, lanes 1..3 continue -->
    <connection from="diverge" to="ramp_off" fromLane="0" toLane="0"/>
    <connection from="diverge" to="main_out" fromLane="1" toLane="0"/>
    <connection from="diverge" to="main_out" fromLane="2" toLane="1"/>
    <connection from="diverge" to="main_out" fromLane="3" toLane="2"/>
</connections>
