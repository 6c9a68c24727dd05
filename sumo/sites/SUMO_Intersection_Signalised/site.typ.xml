<?xml version="1.0" encoding="UTF-8"?>
<types xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/types_file.xsd">
    <!-- approach: lane 0 right+through, lane 1 through, lane 2 left only (see site.con.xml) -->
    <type id="approach" numLanes="3" speed="13.89" priority="2" width="3.3"/>
    <type id="exit"     numLanes="2" speed="13.89" priority="2" width="3.3"/>
</types>
