<root><camera><model><type>perspectiveProjWithDistortion</type><px>-60</px><py>60</py><u0>32</u0><v0>24</v0><kud>x</kud></model></camera></root>
