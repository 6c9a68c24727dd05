<?xml version="1.0" encoding="UTF-8"?>
<!-- Signalised four-way intersection: centre C at (0,0), arm ends 160 m away. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="C" x="0.0"    y="0.0"    type="traffic_light" tlType="static"/>
    <node id="N" x="0.0"    y="160.0"  type="priority"/>
    <node id="S" x="0.0"    y="-160.0" type="priority"/>
    <node id="E" x="160.0"  y="0.0"    type="priority"/>
    <node id="W" x="-160.0" y="0.0"    type="priority"/>
</nodes>
