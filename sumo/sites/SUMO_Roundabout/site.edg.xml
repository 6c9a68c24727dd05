<?xml version="1.0" encoding="UTF-8"?>
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <!-- circulating carriageway, counter-clockwise (right-hand traffic) -->
    <edge id="ring_EN" from="RE" to="RN" type="ring" shape="30.00,0.00 29.63,4.69 28.53,9.27 26.73,13.62 24.27,17.63 21.22,21.22 17.63,24.27 13.62,26.73 9.27,28.53 4.69,29.63 0.00,30.00"/>
    <edge id="ring_NW" from="RN" to="RW" type="ring" shape="0.00,30.00 -4.69,29.63 -9.27,28.53 -13.62,26.73 -17.63,24.27 -21.22,21.22 -24.27,17.63 -26.73,13.62 -28.53,9.27 -29.63,4.69 -30.00,0.00"/>
    <edge id="ring_WS" from="RW" to="RS" type="ring" shape="-30.00,0.00 -29.63,-4.69 -28.53,-9.27 -26.73,-13.62 -24.27,-17.63 -21.22,-21.22 -17.63,-24.27 -13.62,-26.73 -9.27,-28.53 -4.69,-29.63 -0.00,-30.00"/>
    <edge id="ring_SE" from="RS" to="RE" type="ring" shape="-0.00,-30.00 4.69,-29.63 9.27,-28.53 13.62,-26.73 17.63,-24.27 21.22,-21.22 24.27,-17.63 26.73,-13.62 28.53,-9.27 29.63,-4.69 30.00,-0.00"/>
    <!-- arms -->
    <edge id="E_in"  from="E" to="RE" type="arm"/>
    <edge id="E_out" from="RE" to="E" type="arm"/>
    <edge id="N_in"  from="N" to="RN" type="arm"/>
    <edge id="N_out" from="RN" to="N" type="arm"/>
    <edge id="W_in"  from="W" to="RW" type="arm"/>
    <edge id="W_out" from="RW" to="W" type="arm"/>
    <edge id="S_in"  from="S" to="RS" type="arm"/>
    <edge id="S_out" from="RS" to="S" type="arm"/>
</edges>
