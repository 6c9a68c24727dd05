<?xml version="1.0" encoding="UTF-8"?>
<!-- Four-arm roundabout centred at (0,0): ring edge line at radius 30 m, the 4.5 m circulating lane lies just outside it (r = 30..34.5 m), arm ends 150 m beyond the ring. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="RE" x="30.00" y="0.00" type="priority"/>
    <node id="E"  x="180.00" y="0.00" type="priority"/>
    <node id="RN" x="0.00" y="30.00" type="priority"/>
    <node id="N"  x="0.00" y="180.00" type="priority"/>
    <node id="RW" x="-30.00" y="0.00" type="priority"/>
    <node id="W"  x="-180.00" y="0.00" type="priority"/>
    <node id="RS" x="-0.00" y="-30.00" type="priority"/>
    <node id="S"  x="-0.00" y="-180.00" type="priority"/>
</nodes>
