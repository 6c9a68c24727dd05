<?xml version="1.0" encoding="UTF-8"?>
<types xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/types_file.xsd">
    <!-- single circulating lane (a two-lane ring produced lane changes inside the large
         ring-node junctions and occasional collisions/teleports in SUMO 1.15) -->
    <type id="ring" numLanes="1" speed="8.33"  priority="3" width="4.5"/>
    <type id="arm"  numLanes="1" speed="13.89" priority="2" width="3.75"/>
</types>
