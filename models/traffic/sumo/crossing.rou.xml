<!-- crossing (models/traffic/sumo/README.md): w1 and w2 drive west to east, s1 south to north -->
<routes>
    <route id="west_east" edges="WC CE"/>
    <route id="south_north" edges="SC CN"/>
    <vehicle id="w1" route="west_east" depart="0" departPos="5"/>
    <vehicle id="w2" route="west_east" depart="0" departPos="0"/>
    <vehicle id="s1" route="south_north" depart="0" departPos="4"/>
</routes>
