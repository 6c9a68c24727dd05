<?xml version="1.0" encoding="UTF-8"?>
<!-- Highway (eastbound, 3 lanes) with an on-ramp + 200 m acceleration lane and, downstream,
     a 100 m deceleration lane + off-ramp (weaving section between merge and diverge). -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="W" x="-250.0" y="0.0"   type="priority"/>  <!-- mainline start -->
    <node id="R" x="-200.0" y="-55.0" type="priority"/>  <!-- on-ramp start -->
    <node id="A" x="0.0"    y="0.0"   type="priority"/>  <!-- ramp nose: acceleration lane begins -->
    <node id="B" x="200.0"  y="0.0"   type="priority"/>  <!-- acceleration lane ends -->
    <node id="C" x="300.0"  y="0.0"   type="priority"/>  <!-- deceleration lane begins -->
    <node id="D" x="400.0"  y="0.0"   type="priority"/>  <!-- off-ramp gore -->
    <node id="E" x="600.0"  y="0.0"   type="priority"/>  <!-- mainline end -->
    <node id="X" x="580.0"  y="-55.0" type="priority"/>  <!-- off-ramp end -->
</nodes>
