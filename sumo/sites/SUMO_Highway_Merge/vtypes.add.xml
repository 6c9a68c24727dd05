<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicle mix for the highway site. length/width are the box the runner records.
     Vehicles reference type="mix"; duarouter draws the concrete vType per vehicle. -->
<additional xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/additional_file.xsd">
    <vTypeDistribution id="mix">
        <vType id="car" probability="0.55" vClass="passenger" guiShape="passenger"
               length="4.5" width="1.8" height="1.5" minGap="2.5"
               accel="2.6" decel="4.5" emergencyDecel="9.0" tau="1.0" sigma="0.6"
               maxSpeed="50" speedFactor="normc(1.0,0.1,0.2,2)"
               lcStrategic="1.0" lcCooperative="1.0" lcSpeedGain="1.0" lcKeepRight="1.0" lcAssertive="1.0"/>
        <vType id="car_agile" probability="0.15" vClass="passenger" guiShape="passenger/hatchback"
               length="4.2" width="1.8" height="1.45" minGap="2.0"
               accel="3.2" decel="5.0" emergencyDecel="9.0" tau="0.8" sigma="0.7"
               maxSpeed="55" speedFactor="normc(1.12,0.08,0.2,2)"
               lcStrategic="1.0" lcCooperative="0.7" lcSpeedGain="2.0" lcKeepRight="0.5" lcAssertive="1.3"/>
        <vType id="van" probability="0.15" vClass="delivery" guiShape="delivery"
               length="5.5" width="2.0" height="2.4" minGap="2.5"
               accel="2.0" decel="4.0" emergencyDecel="8.0" tau="1.1" sigma="0.6"
               maxSpeed="40" speedFactor="normc(0.95,0.08,0.2,2)"
               lcStrategic="1.0" lcCooperative="1.0" lcSpeedGain="0.8" lcKeepRight="1.0" lcAssertive="1.0"/>
        <vType id="truck" probability="0.15" vClass="truck" guiShape="truck"
               length="12.0" width="2.5" height="3.8" minGap="3.0"
               accel="1.1" decel="3.5" emergencyDecel="7.0" tau="1.3" sigma="0.5"
               maxSpeed="25" speedFactor="normc(0.88,0.05,0.2,2)"
               lcStrategic="1.0" lcCooperative="1.0" lcSpeedGain="0.3" lcKeepRight="2.0" lcAssertive="0.8"/>
    </vTypeDistribution>
</additional>
