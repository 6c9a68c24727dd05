<?xml version="1.0" encoding="UTF-8"?>
<types xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/types_file.xsd">
    <type id="hw3"  numLanes="3" speed="27.78" priority="3" width="3.5"/>
    <type id="hw4"  numLanes="4" speed="27.78" priority="3" width="3.5"/>
    <type id="ramp" numLanes="1" speed="22.22" priority="1" width="3.5"/>
</types>
