<root><camera><image_width>1e20</image_width><image_height>48</image_height><model><type>perspectiveProjWithoutDistortion</type><px>60</px><py>60</py><u0>32</u0><v0>24</v0></model></camera></root>
