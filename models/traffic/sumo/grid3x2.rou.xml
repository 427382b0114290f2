<!-- grid3x2 (models/traffic/sumo/README.md): a, b and c meet at B1; d drives B0 -> C0 -->
<routes>
    <route id="north_east" edges="A0A1 A1B1 B1C1"/>
    <route id="east_north" edges="A0B0 B0B1 B1C1"/>
    <route id="east" edges="B0C0"/>
    <vehicle id="a" route="north_east" depart="0" departPos="0"/>
    <vehicle id="b" route="north_east" depart="0" departPos="5"/>
    <vehicle id="c" route="east_north" depart="0" departPos="4" departSpeed="1"/>
    <vehicle id="d" route="east" depart="0" departPos="0"/>
</routes>
