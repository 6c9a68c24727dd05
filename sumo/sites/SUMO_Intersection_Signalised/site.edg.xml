<?xml version="1.0" encoding="UTF-8"?>
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="N_in"  from="N" to="C" type="approach"/>
    <edge id="S_in"  from="S" to="C" type="approach"/>
    <edge id="E_in"  from="E" to="C" type="approach"/>
    <edge id="W_in"  from="W" to="C" type="approach"/>
    <edge id="N_out" from="C" to="N" type="exit"/>
    <edge id="S_out" from="C" to="S" type="exit"/>
    <edge id="E_out" from="C" to="E" type="exit"/>
    <edge id="W_out" from="C" to="W" type="exit"/>
</edges>
